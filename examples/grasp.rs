//! Rank grasps on an object of the bundled Clubs-style sample with the Franka hand.
//!
//! `cargo run --release --example grasp [SENSOR_DIR TS LABEL]`; without arguments, the first
//! can of the bundled scenes.

use std::path::Path;

use girth::gripper::{Gripper, UrdfOptions};
use girth::io::clubs::{CalibrationSource, Frame, list_scenes, load_frame};
use girth::pipeline::{FrameInput, GraspOptions, Target, grasp};

fn main() -> Result<(), girth::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (clubs, label) = match args.as_slice() {
        [d, t, l] => (
            load_frame(Path::new(d), t, &CalibrationSource::Presets)?,
            l.clone(),
        ),
        _ => first_can(Path::new("datasets/clubs-style/sample"))?,
    };
    let frame = FrameInput::from_clubs(clubs);
    let hand = Gripper::from_urdf(
        Path::new("grippers/franka_hand.urdf"),
        &UrdfOptions::default(),
    )?;
    let report = grasp(
        &frame,
        &Target::Label(label.clone()),
        &hand,
        &GraspOptions::default(),
    )?;
    println!(
        "{label}: {} grasps, rejected {:?}",
        report.plan.grasps.len(),
        report.plan.rejected
    );
    for g in report.plan.json().grasps {
        println!(
            "#{} S = {:.3}, width {:.1} mm, TCP {:.3?} m",
            g.rank,
            g.score,
            g.width_m * 1e3,
            g.tcp_m
        );
    }
    Ok(())
}

/// The first frame of the bundled scenes with a can in it, and the can's label (the first
/// scene has none: there the example used to fall back to label 0, a mug, with no grasp).
fn first_can(root: &Path) -> Result<(Frame, String), girth::Error> {
    for scene in list_scenes(root)? {
        for s in &scene.sensors {
            for ts in &s.timestamps {
                let frame = load_frame(&s.dir, ts, &CalibrationSource::Presets)?;
                let can = frame
                    .labels
                    .iter()
                    .flatten()
                    .find(|l| l.name.starts_with("can"));
                if let Some(name) = can.map(|l| l.name.clone()) {
                    return Ok((frame, name));
                }
            }
        }
    }
    let first = list_scenes(root)?;
    let s = &first[0].sensors[0];
    Ok((
        load_frame(&s.dir, &s.timestamps[0], &CalibrationSource::Presets)?,
        "0".into(),
    ))
}
