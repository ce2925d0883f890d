//! The hold protocol and the physics setup as one serialisable value ([`HoldParams`]).
//!
//! The defaults are the protocol of the hold-simulation issue (VGN's pre-grasp and width test,
//! ACRONYM's close–shake, GraspDataGen's tug sequence) and the rapier setup measured in
//! `shared/notes/rapier-grasp.md`. Every number of a trial is here, so the JSON that
//! `girth grasp --validate-protocol` prints (and `girth eval` echoes) is the whole protocol.

use serde::{Deserialize, Serialize};

use super::SimError;

/// What happens to the objects other than the one grasped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Clutter {
    /// Fixed colliders (default): a neighbour cannot be knocked away, so a hand that needs to
    /// push one aside fails as it would against a wall.
    #[default]
    Fixed,
    /// Dynamic bodies with their own mass, free to be pushed, dragged or lifted along.
    Dynamic,
}

/// The hold protocol and the physics setup (see the [module docs](super) for each step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HoldParams {
    // ---- 1. pre-check and 2. approach
    /// Pre-grasp distance back along the approach, metres (default 0.05).
    pub pregrasp_m: f64,
    /// Approach speed from the pre-grasp to the grasp pose, m/s (default 0.10). The approach
    /// is swept exactly rather than stepped (nothing moves before the hand touches something),
    /// so the speed is part of the protocol's record but cannot change a verdict.
    pub approach_speed_m_s: f64,

    // ---- 3. close (gravity off)
    /// Longest closing time, seconds (default 1.0).
    pub close_max_s: f64,
    /// The fingers have stalled when both move slower than this along the closing axis…, m/s
    /// (default 0.002)…
    pub stall_speed_m_s: f64,
    /// …for this long, seconds (default 0.05).
    pub stall_time_s: f64,
    /// Grip force per pad, newtons; `None`: the gripper's (`Gripper::max_force_n`, from the
    /// URDF's effort limit), or [`DEFAULT_GRIP_FORCE_N`] with a warning when it has none.
    pub grip_force_n: Option<f64>,
    /// Closing speed of each pad, m/s; `None`: the gripper's (`Gripper::max_finger_speed_m_s`,
    /// from the URDF's velocity limit), or [`DEFAULT_FINGER_SPEED_M_S`] with a warning.
    pub finger_speed_m_s: Option<f64>,

    // ---- 4. lift (gravity on)
    /// Lift height against gravity, metres (default 0.10).
    pub lift_m: f64,
    /// Lift speed, m/s (default 0.10).
    pub lift_speed_m_s: f64,
    /// Hold still after the lift, seconds (default 0.5).
    pub hold_s: f64,

    // ---- 5. tug
    /// Tug directions in the hand frame (normalised when used), one tug each, in order
    /// (default GraspDataGen's: `+z`, then 63.4° (atan 2) off it towards `+y`, `−y`, `+x`, `−x`).
    pub tug_directions_hand: Vec<[f64; 3]>,
    /// Duration of each tug, seconds (default 0.5).
    pub tug_s: f64,
    /// Tug force in units of the object's weight, `F = tug_g · g · m` (default 1.0).
    pub tug_g: f64,

    // ---- 6. shake
    /// Translation amplitude along the approach axis, metres (default 0.03).
    pub shake_m: f64,
    /// Rotation amplitude about the closing axis, radians (default 0.25).
    pub shake_rad: f64,
    /// Shake frequency, hertz (default 4).
    pub shake_hz: f64,
    /// Duration of each shake (translation, then rotation), seconds (default 1.0).
    pub shake_s: f64,

    // ---- 7. success
    /// Least opening for a hold, as a fraction of the gripper's maximum (default 0.10, VGN's).
    pub min_opening_fraction: f64,
    /// Largest slip of the object relative to the hand for a hold, metres (default 0.02).
    pub max_slip_m: f64,
    /// A pad touches the object when it pushes on it with at least this force, newtons
    /// (default 0.1, the weight of 10 g).
    pub pad_contact_min_n: f64,

    // ---- materials and bodies
    /// Friction coefficient finger–object (default 0.5).
    pub friction: f64,
    /// Friction coefficient object–environment (default 0.5).
    pub friction_env: f64,
    /// Other objects fixed or dynamic (default fixed).
    pub clutter: Clutter,
    /// Gravitational acceleration, m/s² (default 9.81).
    pub gravity_m_s2: f64,
    /// Mass of each finger body, kg (default 0.05).
    pub finger_mass_kg: f64,
    /// Armature (reflected drive inertia) on each finger's joint, kg (default 0.15): keeps light
    /// fingers from being tossed about by heavy objects (rapier-grasp notes, pitfall 5).
    pub finger_armature_kg: f64,
    /// Mass of the hand body without the fingers, kg; `None`: the URDF's total minus the two
    /// fingers, or 0.7 kg when it gives none.
    pub hand_mass_kg: Option<f64>,
    /// Radius of the contact patch a pad makes on the object, metres (default 0: rigid
    /// pads, point and line contacts only). Real pads are soft and touch over an area, which
    /// resists turning about the contact normal (torsional friction up to (2/3) μ F a for a
    /// uniform patch of radius a) and rolling; rapier gives a curved object one contact point,
    /// which resists neither. Each pad–object contact of one or two points is spread over the
    /// patch (see the [module docs](super), "Pads").
    pub pad_patch_radius_m: f64,
    /// The deepest initial overlap of a fixed neighbour with the object that is taken out
    /// before the trial, metres (default 1 mm, above the ≤ 0.18 mm a settled generated scene
    /// leaves; 0: none): the neighbour is moved off the object along their contact normal, so
    /// that the solver does not push the object out of two fixed bodies at once for the whole
    /// trial (see [`super::hold`]'s `moved_off`).
    pub settle_overlap_m: f64,

    // ---- rapier
    /// Time step, seconds (default 1/480).
    pub dt_s: f64,
    /// Solver substeps per step (rapier's `num_solver_iterations`, default 4).
    pub substeps: usize,
    /// Contact stiffness between dynamic bodies, as a natural frequency, hertz (default 300).
    pub contact_hz: f64,
    /// Contact stiffness against fixed bodies, hertz (default 600).
    pub static_contact_hz: f64,
    /// Damping ratio of the contact springs (default 10, rapier's).
    pub contact_damping_ratio: f64,
    /// Rapier lengths per metre (default 10: the world is simulated in decimetres, every length,
    /// inertia, force, speed and gravity scaled into it and back out, with rapier's
    /// `length_unit` set to match). parry's contact tolerances are absolute; at 1:1 a pad's edge
    /// sank 2.02 mm into a 63 mm can, at ×10 0.07 mm (README, "Penetration").
    pub length_scale: f64,
}

/// Grip force used when neither the gripper nor [`HoldParams::grip_force_n`] gives one, newtons:
/// the Franka Hand's continuous force.
pub const DEFAULT_GRIP_FORCE_N: f64 = 70.0;
/// Finger speed used when neither the gripper nor [`HoldParams::finger_speed_m_s`] gives one,
/// m/s: the Franka Hand's.
pub const DEFAULT_FINGER_SPEED_M_S: f64 = 0.1;
/// Hand mass used when neither the gripper nor [`HoldParams::hand_mass_kg`] gives one, kg.
pub const DEFAULT_HAND_MASS_KG: f64 = 0.7;

impl Default for HoldParams {
    fn default() -> Self {
        Self {
            pregrasp_m: 0.05,
            approach_speed_m_s: 0.10,
            close_max_s: 1.0,
            stall_speed_m_s: 0.002,
            stall_time_s: 0.05,
            grip_force_n: None,
            finger_speed_m_s: None,
            lift_m: 0.10,
            lift_speed_m_s: 0.10,
            hold_s: 0.5,
            tug_directions_hand: vec![
                [0.0, 0.0, 1.0],
                [0.0, 2.0, 1.0],
                [0.0, -2.0, 1.0],
                [2.0, 0.0, 1.0],
                [-2.0, 0.0, 1.0],
            ],
            tug_s: 0.5,
            tug_g: 1.0,
            shake_m: 0.03,
            shake_rad: 0.25,
            shake_hz: 4.0,
            shake_s: 1.0,
            min_opening_fraction: 0.10,
            max_slip_m: 0.02,
            pad_contact_min_n: 0.1,
            friction: 0.5,
            friction_env: 0.5,
            clutter: Clutter::Fixed,
            gravity_m_s2: 9.81,
            finger_mass_kg: 0.05,
            finger_armature_kg: 0.15,
            hand_mass_kg: None,
            pad_patch_radius_m: 0.0,
            settle_overlap_m: 1e-3,
            dt_s: 1.0 / 480.0,
            substeps: 4,
            contact_hz: 300.0,
            static_contact_hz: 600.0,
            contact_damping_ratio: 10.0,
            length_scale: 10.0,
        }
    }
}

impl HoldParams {
    /// VGN's protocol (`girth ... --protocol vgn`): the same close and 10 cm lift, no tug and no
    /// shake, and VGN's success, the object still between both pads after the lift however far
    /// it slid in them (`max_slip_m` = the lift: an object the pads leave behind loses pad
    /// contact and fails on that). The physics setup is this module's default.
    pub fn vgn() -> Self {
        let d = Self::default();
        Self {
            tug_directions_hand: Vec::new(),
            shake_s: 0.0,
            max_slip_m: d.lift_m,
            ..d
        }
    }

    /// Checks every number against its range; the error names the field.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field: &'static str, value: f64, why: &'static str| {
            Err(SimError::BadParam { field, value, why })
        };
        let positive = [
            ("approach_speed_m_s", self.approach_speed_m_s),
            ("close_max_s", self.close_max_s),
            ("stall_speed_m_s", self.stall_speed_m_s),
            ("stall_time_s", self.stall_time_s),
            ("lift_speed_m_s", self.lift_speed_m_s),
            ("shake_hz", self.shake_hz),
            ("max_slip_m", self.max_slip_m),
            ("friction", self.friction),
            ("friction_env", self.friction_env),
            ("finger_mass_kg", self.finger_mass_kg),
            ("dt_s", self.dt_s),
            ("contact_hz", self.contact_hz),
            ("static_contact_hz", self.static_contact_hz),
            ("contact_damping_ratio", self.contact_damping_ratio),
        ];
        if !(self.length_scale.is_finite() && (1e-3..=1e4).contains(&self.length_scale)) {
            return bad(
                "length_scale",
                self.length_scale,
                "must be within [0.001, 10000]",
            );
        }
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value, "must be finite and > 0");
            }
        }
        let non_negative = [
            ("pregrasp_m", self.pregrasp_m),
            ("lift_m", self.lift_m),
            ("hold_s", self.hold_s),
            ("tug_s", self.tug_s),
            ("tug_g", self.tug_g),
            ("shake_m", self.shake_m),
            ("shake_rad", self.shake_rad),
            ("shake_s", self.shake_s),
            ("pad_contact_min_n", self.pad_contact_min_n),
            ("gravity_m_s2", self.gravity_m_s2),
            ("finger_armature_kg", self.finger_armature_kg),
            ("pad_patch_radius_m", self.pad_patch_radius_m),
            ("settle_overlap_m", self.settle_overlap_m),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return bad(field, value, "must be finite and ≥ 0");
            }
        }
        for (field, value) in [
            ("grip_force_n", self.grip_force_n),
            ("finger_speed_m_s", self.finger_speed_m_s),
            ("hand_mass_kg", self.hand_mass_kg),
        ] {
            if let Some(v) = value
                && !(v.is_finite() && v > 0.0)
            {
                return bad(field, v, "must be finite and > 0");
            }
        }
        if !(self.min_opening_fraction.is_finite()
            && (0.0..1.0).contains(&self.min_opening_fraction))
        {
            return bad(
                "min_opening_fraction",
                self.min_opening_fraction,
                "must be within [0, 1)",
            );
        }
        if self.dt_s > 0.01 {
            return bad("dt_s", self.dt_s, "must be at most 0.01 s (100 Hz)");
        }
        if self.substeps == 0 || self.substeps > 64 {
            return bad("substeps", self.substeps as f64, "must be within 1..=64");
        }
        for d in &self.tug_directions_hand {
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if !(n.is_finite() && n > 0.0) {
                return bad(
                    "tug_directions_hand",
                    n,
                    "each direction must be finite and non-zero",
                );
            }
        }
        // Bound the simulated time, so that no input can make a trial run for hours.
        let total = self.close_max_s
            + self.lift_m / self.lift_speed_m_s
            + self.hold_s
            + self.tug_s * self.tug_directions_hand.len() as f64
            + 2.0 * self.shake_s;
        if total > 120.0 {
            return bad(
                "protocol duration",
                total,
                "the phases add up to more than 120 s simulated",
            );
        }
        Ok(())
    }

    /// The longest simulated time of a trial, seconds (every phase run to its end).
    pub fn max_sim_time_s(&self) -> f64 {
        self.close_max_s
            + self.lift_m / self.lift_speed_m_s
            + self.hold_s
            + self.tug_s * self.tug_directions_hand.len() as f64
            + 2.0 * self.shake_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_protocol_round_trips_through_json_and_validates() {
        let p = HoldParams::default();
        p.validate().unwrap();
        let text = serde_json::to_string(&p).unwrap();
        let back: HoldParams = serde_json::from_str(&text).unwrap();
        assert_eq!(back, p);
        // Close ≤ 1 s, lift 1 s, hold 0.5 s, five tugs of 0.5 s, two shakes of 1 s.
        assert!((p.max_sim_time_s() - 7.0).abs() < 1e-12);
    }

    #[test]
    fn bad_numbers_are_named() {
        let p = HoldParams {
            friction: f64::NAN,
            ..Default::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("friction"));
        let p = HoldParams {
            tug_directions_hand: vec![[0.0, 0.0, 0.0]],
            ..Default::default()
        };
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("tug_directions_hand")
        );
        let p = HoldParams {
            hold_s: 1e6,
            ..Default::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("120 s"));
    }
}
