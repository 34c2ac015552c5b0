//! The check of a plan read from a file, done completely before the first command goes to a rig: the start
//! fits the robot, the steps lock before they drive, every duration is a finite, non-negative and bounded
//! number of seconds, and every drive is one the structure can take — tracked by the same local forward
//! kinematics as ValidPath (`maneuver::drive`) from the previous pose with the locked pair holding its
//! phi, within every joint range, collision-free, clear of parallel singularities, and ending at the step's
//! pose. On the servo card nothing else would notice a drive the structure cannot follow.

use super::{Plan, PlanError, Step};
use crate::kinematics::{LockedPair, Pose, inverse_position, leg_states};
use crate::maneuver::{Drive, PathOptions, drive};
use crate::model::{LEGS, RobotModel};

/// The longest a single drive may take, seconds (its `duration`, or its time at the actuator speed).
pub const MAX_STEP_SECONDS: f64 = 3600.0;
/// The longest a whole plan may drive, seconds.
pub const MAX_PLAN_SECONDS: f64 = 24.0 * 3600.0;
/// Largest difference, metres, between `start.lengths` and the inverse kinematics of `start.pose`.
pub const START_TOLERANCE: f64 = 1e-6;
/// How the drives are tracked: the planner's path check (its end tolerance, 1e-6), with only a structural
/// singularity floor — a plan made with a lower `--singular-threshold` is still the operator's choice.
fn tracking() -> PathOptions {
    PathOptions { singular_threshold: 1e-3, ..PathOptions::default() }
}

impl Plan {
    /// Checks the whole plan against `model`; the first problem found, naming its step (from 1).
    pub fn validate(&self, model: &RobotModel) -> Result<(), PlanError> {
        let start = Pose::from_array(self.start.pose);
        check_start(model, self, &start)?;
        let (mut pose, mut lengths) = (start, self.start.lengths);
        let mut pair: Option<LockedPair> = None;
        let mut total = 0.0;
        for (k, step) in self.steps.iter().enumerate() {
            let bad = |problem: String| PlanError::BadStep { step: k + 1, problem };
            match step {
                Step::Lock { lock } => pair = Some(pair_of(*lock).map_err(bad)?),
                Step::Drive { drive: d } => {
                    let Some(pair) = pair else {
                        let problem = "a drive before any lock step: the first step must lock a pair (all \
                                       brakes are locked when a plan starts)";
                        return Err(bad(problem.into()));
                    };
                    total += seconds(model, &lengths, d).map_err(bad)?;
                    let end = Pose::from_array(d.pose);
                    track(model, pair, &pose, &lengths, d, &end).map_err(bad)?;
                    (pose, lengths) = (end, d.lengths);
                }
            }
        }
        if total > MAX_PLAN_SECONDS {
            return Err(PlanError::BadPlan(format!(
                "the drives take {total:.0} s in all, more than {MAX_PLAN_SECONDS} s (a day)"
            )));
        }
        Ok(())
    }
}

fn pair_of(lock: [usize; 2]) -> Result<LockedPair, String> {
    let ok = lock.iter().all(|l| (1..=LEGS).contains(l));
    ok.then(|| LockedPair::new(lock[0] - 1, lock[1] - 1))
        .flatten()
        .ok_or_else(|| format!("lock {lock:?} needs two different legs from 1 to {LEGS}"))
}

fn check_start(model: &RobotModel, plan: &Plan, start: &Pose) -> Result<(), PlanError> {
    let bad = |m: String| PlanError::BadStart(m);
    if !start.is_finite() || plan.start.lengths.iter().any(|l| !l.is_finite()) {
        return Err(bad("the start pose or lengths are not finite".into()));
    }
    let ik = inverse_position(model, start);
    if let Some(v) = ik.violations.first() {
        return Err(bad(format!("the start pose is out of reach ({v})")));
    }
    let ik = ik.lengths();
    let off = (0..LEGS).map(|k| (ik[k] - plan.start.lengths[k]).abs()).fold(0.0, f64::max);
    if off > START_TOLERANCE {
        return Err(bad(format!(
            "the lengths differ by {:.3} mm from those of the start pose for this robot",
            off * 1e3
        )));
    }
    Ok(())
}

/// The drive's time: its `duration` where it asks for one, at least its time at the actuator speed limits;
/// both must be finite, non-negative and at most [`MAX_STEP_SECONDS`].
fn seconds(model: &RobotModel, from: &[f64; LEGS], d: &super::Drive) -> Result<f64, String> {
    if d.lengths.iter().chain(&d.pose).any(|v| !v.is_finite()) {
        return Err("drive has a value that is not a finite number".into());
    }
    if let Some(t) = d.duration
        && !(t.is_finite() && (0.0..=MAX_STEP_SECONDS).contains(&t))
    {
        let t = if t.abs() < 1e9 { t.to_string() } else { format!("{t:e}") };
        return Err(format!("duration {t} s is not a number of seconds from 0 to {MAX_STEP_SECONDS}"));
    }
    let fastest = model.drive_duration(from, &d.lengths);
    if !(fastest.is_finite() && fastest <= MAX_STEP_SECONDS) {
        return Err(format!(
            "the drive takes {fastest:.0} s at the actuator speed limits, more than {MAX_STEP_SECONDS} s"
        ));
    }
    Ok(d.duration.unwrap_or(0.0).max(fastest))
}

/// Tracks the drive from `pose` with `pair` locked at its phi there; it must reach `end`.
fn track(
    model: &RobotModel,
    pair: LockedPair,
    pose: &Pose,
    from: &[f64; LEGS],
    d: &super::Drive,
    end: &Pose,
) -> Result<(), String> {
    let legs = leg_states(model, pose);
    let phi = pair.locked().map(|k| legs[k].phi);
    let motion = Drive { pair, phi, from: *from, to: d.lengths, start: *pose, end: *end };
    drive(model, &motion, &tracking()).map(|_| ()).map_err(|status| {
        let [i, j] = pair.one_based();
        format!(
            "the structure cannot drive to these lengths with legs {i},{j} locked ({}: {}); plan again with \
             `rbrps plan`",
            status.as_str(),
            status_meaning(status.as_str())
        )
    })
}

fn status_meaning(status: &str) -> &'static str {
    match status {
        "joint_limits" => "a joint range or the stroke is left on the way",
        "collision" => "legs collide on the way",
        "singular" => "it passes through a parallel singularity",
        "branch_jump" => "it does not end at the step's pose",
        _ => "no assembly of the lengths with that pair locked",
    }
}
