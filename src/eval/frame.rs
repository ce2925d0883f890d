//! The simulation side of a generated frame and the one call of the hold test.

use nalgebra::Vector3;

use super::{EvalError, EvalOptions};
use crate::gripper::Gripper;
use crate::io::truth::Truth;
use crate::sim::{Environment, GraspPose, HoldResult, Object, SimError, hold};

/// The simulation side of a generated frame: every object from its truth, gravity, the box.
pub(super) struct FrameSim {
    pub gravity: Vector3<f64>,
    pub container: Vec<crate::container::ContainerBox>,
    /// By truth object, in truth order.
    pub objects: Vec<Object>,
}

impl FrameSim {
    pub fn new(truth: &Truth, dir: &std::path::Path, frame: &str) -> Result<Self, EvalError> {
        let objects = truth
            .objects
            .iter()
            .map(|o| Object::from_truth(o, dir))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|source| EvalError::Sim {
                frame: frame.to_string(),
                source,
            })?;
        Ok(Self {
            gravity: Environment::gravity_from_truth(truth),
            container: crate::container::container_from_truth(truth),
            objects,
        })
    }

    /// The environment of truth object `k`: every other object (fixed or dynamic as the
    /// protocol says), the box, gravity.
    pub fn environment(&self, k: usize) -> Result<Environment, SimError> {
        let mut e = Environment::new(self.gravity)?;
        e.container = self.container.clone();
        e.others = self
            .objects
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != k)
            .map(|(_, o)| o.clone())
            .collect();
        Ok(e)
    }
}

/// The hold test of one grasp pose on truth object `k` of the frame. The one place the
/// evaluation calls the simulation (to be swapped for the pipeline's validation of a plan).
pub(super) fn hold_trial(
    pose: &GraspPose,
    gripper: &Gripper,
    sim: &FrameSim,
    k: usize,
    opts: &EvalOptions,
) -> Result<HoldResult, SimError> {
    let env = sim.environment(k)?;
    hold(pose, gripper, &sim.objects[k], &env, &opts.hold)
}
