//! The simulated rig: four actuators that move towards their targets at the model's speed limit, four
//! fail-safe brakes with engage and release delays, and the platform pose found by forward-kinematics
//! tracking of the locked pair ([`PoseTracker`]: `Closure::solve_near` from the previous pose), so the
//! released legs' `phi` follow the platform as on the real robot.
//!
//! It checks the physics the controller must respect: actuators that move while the structure is rigid
//! (not exactly two brakes free) are reported as [`RigError::Jammed`]; a lost pose as
//! [`RigError::Tracking`]. Both latch: a real rig in that state needs a person.

use super::{Rig, RigError, RigOutput, RigReading};
use crate::kinematics::{LockedPair, Pose, PoseTracker, leg_states};
use crate::model::{LEGS, RobotModel};
use std::time::Duration;

/// Timings of the simulated brakes, and whether the pose is tracked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Time from a brake's lock command until it holds.
    pub engage_delay: Duration,
    /// Time from a brake's release command until its joint is free.
    pub release_delay: Duration,
    /// Track the platform pose (off: lengths and brakes only, any lengths allowed).
    pub track_pose: bool,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            engage_delay: Duration::from_millis(25),
            release_delay: Duration::from_millis(15),
            track_pose: true,
        }
    }
}

/// The simulated robot.
#[derive(Debug, Clone)]
pub struct SimRig {
    model: RobotModel,
    options: SimOptions,
    lengths: [f64; LEGS],
    targets: [f64; LEGS],
    release_cmd: [bool; LEGS],
    changed_at: [Duration; LEGS],
    engaged: [bool; LEGS],
    tracker: PoseTracker,
    last: Option<Duration>,
    broken: Option<RigError>,
}

impl SimRig {
    /// The robot at its home pose, every brake engaged.
    pub fn new(model: &RobotModel, options: SimOptions) -> Self {
        Self::at(model, &model.home, options)
    }

    /// The robot at `pose` (its legs' `phi` from the geometry there), every brake engaged. The pose is the
    /// caller's to check for reach.
    pub fn at(model: &RobotModel, pose: &Pose, options: SimOptions) -> Self {
        let lengths = leg_states(model, pose).map(|l| l.length);
        Self {
            model: model.clone(),
            options,
            lengths,
            targets: lengths,
            release_cmd: [false; LEGS],
            changed_at: [Duration::ZERO; LEGS],
            engaged: [true; LEGS],
            tracker: PoseTracker::new(model, pose),
            last: None,
            broken: None,
        }
    }

    /// The platform pose as last tracked (the start pose while `track_pose` is off).
    pub fn pose(&self) -> Pose {
        self.tracker.pose()
    }

    fn update_brakes(&mut self, now: Duration) {
        for k in 0..LEGS {
            let waited = now.saturating_sub(self.changed_at[k]);
            if self.release_cmd[k] && self.engaged[k] && waited >= self.options.release_delay {
                self.engaged[k] = false;
            } else if !self.release_cmd[k] && !self.engaged[k] && waited >= self.options.engage_delay {
                self.engaged[k] = true;
            }
        }
    }

    fn move_actuators(&mut self, dt: f64) -> Result<(), RigError> {
        let next: [f64; LEGS] = std::array::from_fn(|k| {
            let max = self.model.legs[k].speed * dt;
            self.lengths[k] + (self.targets[k] - self.lengths[k]).clamp(-max, max)
        });
        if next == self.lengths {
            return Ok(());
        }
        let Some(pair) = LockedPair::of_free(self.engaged.map(|e| !e)) else {
            return Err(RigError::Jammed { engaged: self.engaged.iter().filter(|&&e| e).count() });
        };
        if self.options.track_pose {
            self.track(pair, next)?;
        }
        self.lengths = next;
        Ok(())
    }

    fn track(&mut self, pair: LockedPair, lengths: [f64; LEGS]) -> Result<(), RigError> {
        self.tracker.follow(&self.model, pair, lengths).map_err(|failure| RigError::Tracking { failure })?;
        Ok(())
    }
}

impl Rig for SimRig {
    fn read(&mut self, now: Duration) -> Result<RigReading, RigError> {
        if let Some(e) = &self.broken {
            return Err(e.clone());
        }
        let dt = self.last.map_or(0.0, |t| now.saturating_sub(t).as_secs_f64());
        self.last = Some(now);
        self.update_brakes(now);
        if let Err(e) = self.move_actuators(dt) {
            self.broken = Some(e.clone());
            return Err(e);
        }
        let pose = self.options.track_pose.then(|| self.tracker.pose().to_array());
        Ok(RigReading { lengths: self.lengths, engaged: self.engaged, pose, settling: false, device: None })
    }

    fn apply(&mut self, now: Duration, out: &RigOutput) -> Result<(), RigError> {
        for k in 0..LEGS {
            if out.targets[k].is_finite() {
                self.targets[k] = self.model.legs[k].stroke.clamp(out.targets[k]);
            }
            if out.release[k] != self.release_cmd[k] {
                self.release_cmd[k] = out.release[k];
                self.changed_at[k] = now;
            }
        }
        Ok(())
    }

    fn safe_stop(&mut self) {
        let now = self.last.unwrap_or_default();
        for k in 0..LEGS {
            if self.release_cmd[k] {
                self.release_cmd[k] = false;
                self.changed_at[k] = now;
            }
        }
        self.targets = self.lengths;
    }
}
