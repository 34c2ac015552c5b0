//! Pose tracking: the platform followed from a known pose through measured leg lengths, as the robot moves.
//!
//! The lengths alone do not fix the pose (two locked legs leave their plane angles `phi` open: a 2-D family
//! per set of lengths), but a pose known once does: while legs `i,j` are locked their `phi` stay what they
//! were when the brakes took them, so each new set of lengths is solved by [`Closure::solve_near`] from the
//! previous pose (paper eqs. 1–9), and the released legs' `phi` follow the platform. The simulated rig and
//! the servo card's pose both come from here.
//!
//! It knows the model and the closure equations; not which rig the lengths come from.

use super::{Closure, FkFailure, LockedPair, NewtonOptions, Pose, leg_states};
use crate::model::{LEGS, RobotModel};

/// The tracked pose and every leg's plane angle `phi`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseTracker {
    pose: Pose,
    phi: [f64; LEGS],
}

impl PoseTracker {
    /// Tracking from `pose`, every leg's `phi` taken from the geometry there.
    pub fn new(model: &RobotModel, pose: &Pose) -> Self {
        Self { pose: *pose, phi: leg_states(model, pose).map(|l| l.phi) }
    }

    /// The pose as last tracked.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// The platform at `lengths` with `pair` locked, solved from the last pose. On failure (a parallel
    /// singularity, or lengths too far from the last ones for Newton's steps) the tracker is unchanged.
    pub fn follow(
        &mut self,
        model: &RobotModel,
        pair: LockedPair,
        lengths: [f64; LEGS],
    ) -> Result<Pose, FkFailure> {
        let [i, j] = pair.locked();
        let closure = Closure { pair, phi: [self.phi[i], self.phi[j]], lengths };
        let solution = closure.solve_near(model, &self.pose, &NewtonOptions::default())?;
        self.pose = solution.pose;
        let legs = leg_states(model, &self.pose);
        for k in pair.released() {
            self.phi[k] = legs[k].phi;
        }
        Ok(self.pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse_position;

    #[test]
    fn following_the_lengths_of_a_motion_of_the_locked_pair_gives_back_its_poses() {
        let model = RobotModel::builtin();
        let pair = LockedPair::new(0, 1).unwrap();
        let mut tracker = PoseTracker::new(&model, &model.home);
        // A motion that keeps legs 1 and 2 in their planes: the closure's own solutions along a ramp of
        // the free legs' lengths.
        let home = leg_states(&model, &model.home).map(|l| l.length);
        let phi = leg_states(&model, &model.home).map(|l| l.phi);
        let mut truth = model.home;
        for step in 1..=50 {
            let s = f64::from(step) * 2e-4;
            let lengths = [home[0] + s, home[1] - s, home[2] + 0.5 * s, home[3]];
            let closure = Closure { pair, phi: [phi[0], phi[1]], lengths };
            truth = closure.solve_near(&model, &truth, &NewtonOptions::default()).unwrap().pose;
            let tracked = tracker.follow(&model, pair, lengths).unwrap();
            assert!((tracked.translation - truth.translation).norm() < 1e-9, "step {step}");
        }
        let ik = inverse_position(&model, &tracker.pose());
        assert!(ik.violations.is_empty(), "{:?}", ik.violations);
    }
}
