//! girth's integration tests, as one test binary: each module is one area's tests (a file beside
//! this one). One binary links the library (and rapier) once, where one binary per file linked it
//! 19 times. A new test file must be declared here; the `layers` test refuses a `tests/*.rs` that
//! is not.

mod common;
mod grasp_common;

mod clear_cli;
mod clear_exhaustive;
mod clear_settle;
mod collide_hidden;
mod collide_surface;
mod eval_cli;
mod grasp_coverage;
mod grasp_families;
mod grasp_outputs;
mod grasp_pads;
mod grasp_plan;
mod grasp_roll;
mod gripper_bundled;
mod gripper_cli;
mod gripper_errors;
mod gripper_linkage;
mod gripper_panda;
mod layers;
mod measure_analytic;
mod measure_border;
mod measure_cli;
mod measure_ends;
mod measure_projection;
mod measure_standing;
mod pipeline_cli;
mod robust_fuzz;
mod robust_inputs;
mod robust_labels;
mod robust_urdf;
mod scene_cli;
mod scene_generate;
mod scene_measure;
mod scene_reader;
mod scene_render;
mod scene_sample;
mod scene_settle;
mod scene_truth;
mod segment_rgbd;
mod segment_sam;
mod sim_hold;
mod verify_plan;
