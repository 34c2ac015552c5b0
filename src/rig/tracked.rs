//! A pose for a rig that measures only leg lengths (the servo card): [`Tracked`] follows the platform from a
//! start pose the operator states (`rbrps controller --port … --pose home`) through every reading, by
//! [`PoseTracker`], with the locked pair taken from the brakes that hold.
//!
//! The policy: a pose is reported only while it is certain. It is lost for good (until the controller is
//! started again with a pose) when the actuators move while the structure is rigid (not exactly two legs
//! free), when forward kinematics cannot follow the lengths, or when the rig fails (a late, garbled or
//! unplugged card may have moved its outputs unseen). A stop, a watchdog or a reset keeps it: the brakes lock
//! at rest and the lengths stay known. It knows the model and the [`Rig`] trait; not the card's wire format
//! or the controller's rules.

use super::{Rig, RigError, RigOutput, RigReading};
use crate::kinematics::{FkFailure, LockedPair, Pose, PoseTracker};
use crate::model::{LEGS, RobotModel};
use std::time::Duration;

/// How far the lengths may drift while the structure is rigid before the pose is given up, metres (the
/// card's resolution is a few µm; a leg that moved this much with every brake on jammed the structure).
pub const RIGID_DRIFT: f64 = 1e-4;

/// Why a tracked pose was given up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseLost {
    /// The lengths changed while not exactly two legs were free.
    #[error("leg {leg} moved {moved_mm:.3} mm while {engaged} brakes held")]
    MovedWhileRigid {
        /// The leg that moved most, 1-based.
        leg: usize,
        /// How far, millimetres.
        moved_mm: f64,
        /// Brakes engaged at the time.
        engaged: usize,
    },
    /// Forward kinematics could not follow the lengths.
    #[error("forward kinematics lost the platform: {failure}")]
    Tracking {
        /// Why the tracker gave up.
        failure: FkFailure,
    },
    /// The rig failed; what its actuators did meanwhile is not known.
    #[error("the rig failed: {error}")]
    RigFailed {
        /// The rig's error.
        error: RigError,
    },
}

/// A rig whose readings carry the tracked pose where the rig itself reports none.
#[derive(Debug)]
pub struct Tracked<R> {
    rig: R,
    model: RobotModel,
    tracker: Option<PoseTracker>,
    /// The lengths the pose was last tracked at (`None` until the first reading).
    at: Option<[f64; LEGS]>,
    lost: Option<PoseLost>,
}

impl<R: Rig> Tracked<R> {
    /// `rig` tracked from `start` (where the platform stands, every brake locked), or with no pose at all.
    pub fn new(rig: R, model: &RobotModel, start: Option<Pose>) -> Self {
        let tracker = start.map(|p| PoseTracker::new(model, &p));
        Self { rig, model: model.clone(), tracker, at: None, lost: None }
    }

    /// The pose as last tracked, if it is still known.
    pub fn pose(&self) -> Option<Pose> {
        self.tracker.map(|t| t.pose())
    }

    /// Why the pose was given up, if it was.
    pub fn lost(&self) -> Option<&PoseLost> {
        self.lost.as_ref()
    }

    fn lose(&mut self, why: PoseLost) {
        if self.tracker.take().is_some() {
            self.lost = Some(why);
        }
    }

    /// Follows the platform to this reading's lengths.
    fn follow(&mut self, reading: &RigReading) -> Result<(), PoseLost> {
        let Some(tracker) = &mut self.tracker else { return Ok(()) };
        let lengths = reading.lengths;
        let at = *self.at.get_or_insert(lengths);
        if let Some(pair) = LockedPair::of_free(reading.engaged.map(|e| !e)) {
            if lengths != at {
                tracker
                    .follow(&self.model, pair, lengths)
                    .map_err(|failure| PoseLost::Tracking { failure })?;
                self.at = Some(lengths);
            }
            return Ok(());
        }
        // Rigid: the platform cannot move; lengths that do mean a jam (or a card that moved on its own).
        let (leg, moved) = (0..LEGS)
            .map(|k| (k, (lengths[k] - at[k]).abs()))
            .fold((0, 0.0), |m, d| if d.1 > m.1 { d } else { m });
        if moved > RIGID_DRIFT || !moved.is_finite() {
            return Err(PoseLost::MovedWhileRigid {
                leg: leg + 1,
                moved_mm: moved * 1e3,
                engaged: reading.engaged.iter().filter(|&&e| e).count(),
            });
        }
        Ok(())
    }
}

impl<R: Rig> Rig for Tracked<R> {
    fn read(&mut self, now: Duration) -> Result<RigReading, RigError> {
        let mut reading = match self.rig.read(now) {
            Ok(r) => r,
            Err(error) => {
                self.lose(PoseLost::RigFailed { error: error.clone() });
                return Err(error);
            }
        };
        if reading.pose.is_none() {
            if let Err(why) = self.follow(&reading) {
                self.lose(why);
            }
            reading.pose = self.pose().map(|p| p.to_array());
        }
        Ok(reading)
    }

    fn apply(&mut self, now: Duration, out: &RigOutput) -> Result<(), RigError> {
        self.rig.apply(now, out).inspect_err(|error| self.lose(PoseLost::RigFailed { error: error.clone() }))
    }

    fn safe_stop(&mut self) {
        self.rig.safe_stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::leg_states;
    use crate::rig::sim::{SimOptions, SimRig};

    const MS: Duration = Duration::from_millis(1);

    /// The simulated rig with its own pose tracking off: lengths and brakes only, like the card.
    fn blind(model: &RobotModel) -> SimRig {
        SimRig::new(model, SimOptions { track_pose: false, ..SimOptions::default() })
    }

    fn output(targets: [f64; LEGS], release: [bool; LEGS]) -> RigOutput {
        RigOutput { targets, release }
    }

    #[test]
    fn the_tracked_pose_of_a_blind_rig_is_the_seeing_rigs_through_drives_and_a_switch() {
        let model = RobotModel::builtin();
        let mut seeing = SimRig::new(&model, SimOptions::default());
        let mut tracked = Tracked::new(blind(&model), &model, Some(model.home));
        let home = leg_states(&model, &model.home).map(|l| l.length);
        // Pair 1,2 locked (legs 3,4 free), drive; then 3,4 locked (1,2 free), drive.
        // Brakes change only at rest, as the controller does it: release, drive, lock, release, drive.
        let a = [home[0], home[1], home[2] + 0.004, home[3] - 0.003];
        let b = [home[0] - 0.003, home[1] + 0.002, a[2], a[3]];
        let phases = [
            ([false, false, true, true], home),
            ([false, false, true, true], a),
            ([false, false, false, false], a),
            ([true, true, false, false], a),
            ([true, true, false, false], b),
        ];
        let mut t = Duration::ZERO;
        for (release, targets) in phases {
            for _ in 0..400 {
                t += MS * 5;
                let out = output(targets, release);
                seeing.apply(t, &out).unwrap();
                tracked.apply(t, &out).unwrap();
                let truth = seeing.read(t).unwrap().pose.unwrap();
                let got = tracked.read(t).unwrap().pose.expect("the pose is known");
                assert!((0..6).all(|k| (truth[k] - got[k]).abs() < 1e-9), "{truth:?} vs {got:?} at {t:?}");
            }
        }
        assert!(tracked.lost().is_none());
    }

    /// A rig whose lengths are whatever the test says, every brake engaged: a jammed card.
    struct Scripted(RigReading);

    impl Rig for Scripted {
        fn read(&mut self, _: Duration) -> Result<RigReading, RigError> {
            Ok(self.0)
        }
        fn apply(&mut self, _: Duration, _: &RigOutput) -> Result<(), RigError> {
            Err(RigError::Lost { message: "unplugged".into() })
        }
        fn safe_stop(&mut self) {}
    }

    #[test]
    fn lengths_that_move_while_rigid_or_a_failed_rig_lose_the_pose_for_good() {
        let model = RobotModel::builtin();
        let home = leg_states(&model, &model.home).map(|l| l.length);
        let reading =
            RigReading { lengths: home, engaged: [true; LEGS], pose: None, settling: false, device: None };
        let mut rig = Tracked::new(Scripted(reading), &model, Some(model.home));
        assert!(rig.read(MS).unwrap().pose.is_some());
        // A drift below the card's resolution keeps it; a leg that moves while rigid does not.
        rig.rig.0.lengths[1] += 0.5 * RIGID_DRIFT;
        assert!(rig.read(MS).unwrap().pose.is_some());
        rig.rig.0.lengths[1] += RIGID_DRIFT;
        assert!(rig.read(MS).unwrap().pose.is_none());
        assert!(
            matches!(rig.lost(), Some(PoseLost::MovedWhileRigid { leg: 2, engaged: 4, .. })),
            "{:?}",
            rig.lost()
        );
        // Back at the old lengths, still lost: nothing says the platform is where it was.
        rig.rig.0.lengths = home;
        assert!(rig.read(MS).unwrap().pose.is_none());

        let mut failed = Tracked::new(Scripted(rig.rig.0), &model, Some(model.home));
        assert!(failed.apply(MS, &output(home, [false; LEGS])).is_err());
        assert!(failed.read(MS).unwrap().pose.is_none());
        assert!(matches!(failed.lost(), Some(PoseLost::RigFailed { .. })));
    }

    #[test]
    fn without_a_start_pose_nothing_is_reported() {
        let model = RobotModel::builtin();
        let mut rig = Tracked::new(blind(&model), &model, None);
        assert_eq!(rig.read(MS).unwrap().pose, None);
        assert!(rig.lost().is_none());
    }
}
