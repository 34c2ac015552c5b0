//! The check of a plan against the robot, done completely before the first command goes to a rig (what a
//! plan is by itself — finite numbers, pairs, bounded durations, a lock before the first drive — holds for
//! every `Plan` already): it was made for this robot ([`Plan::check_robot`]), the start fits the robot, no
//! drive takes longer than a bounded time ([`super::Drive::effective_duration`]), every drive is one the
//! structure can take — tracked by the same local forward kinematics as ValidPath (`maneuver::drive`) from
//! the previous pose with the locked pair holding its phi, within every joint range, collision-free, clear
//! of parallel singularities, within the ratings of the actuators and of the locked pair's brakes under the
//! plan's load (`summary.load`, else the robot's own weight), and ending at the step's pose — and the last
//! drive ends at the goal (a plan without drives starts there). On the servo card nothing else would notice
//! a drive the structure cannot follow, or a brake that slips.

use super::{LockedDrive, Plan, PlanError, StartProblem, WholeProblem};
use crate::kinematics::{LegPeaks, Load, Pose, inverse_position, leg_states};
use crate::maneuver::{Drive, Motion, PathOptions, Status, drive};
use crate::model::{LEGS, RobotModel};

/// The longest a single drive may take, seconds (its `duration`, or its time at the actuator speed).
pub const MAX_STEP_SECONDS: f64 = 3600.0;
/// The longest a whole plan may drive, seconds.
pub const MAX_PLAN_SECONDS: f64 = 24.0 * 3600.0;
/// Largest difference, metres, between `start.lengths` and the inverse kinematics of `start.pose`.
pub const START_TOLERANCE: f64 = 1e-6;
/// Largest difference between where the last drive ends and `goal`: metres of position and of lengths,
/// radians of rotation (the planner's own end tolerance, as for every step's pose).
pub const GOAL_TOLERANCE: f64 = 1e-6;
/// How far past a rating a drive may go: ValidPath checks the forces at its steps (at most 6 mm of leg
/// travel apart), and a maneuver driven backwards is stepped at other points of the same path, so the
/// largest use found along it differs between the two directions by a fraction of a percent.
pub const RATING_SLACK: f64 = 0.01;
/// How the drives are tracked: the planner's path check (its end tolerance, 1e-6), with only a structural
/// singularity floor — a plan made with a lower `--singular-threshold` is still the operator's choice — under
/// `load`, within `max_use` of every rating.
fn tracking(load: Load, max_use: f64) -> PathOptions {
    PathOptions { singular_threshold: 1e-3, load, max_use, ..PathOptions::default() }
}

impl Plan {
    /// Refuses a plan made for another robot than `model` (its `model_hash`), or for none (a plan without
    /// `model_hash`, as another program may write), unless `any_robot`: then it is the caller's choice, and
    /// [`Plan::validate`] still checks every step against `model`.
    pub fn check_robot(&self, model: &RobotModel, any_robot: bool) -> Result<(), PlanError> {
        let this = model.hash();
        let short = |h: &str| h.chars().take(12).collect::<String>();
        match &self.model_hash {
            _ if any_robot => Ok(()),
            Some(h) if *h == this => Ok(()),
            Some(h) => Err(PlanError::OtherRobot { plan: short(h), this: short(&this) }),
            None => Err(PlanError::NoRobot),
        }
    }

    /// Checks the whole plan against `model`; the first problem found, naming its step (from 1).
    pub fn validate(&self, model: &RobotModel) -> Result<(), PlanError> {
        check_start(model, self)?;
        self.walk(model, &tracking(self.load(), 1.0 + RATING_SLACK))?;
        check_goal(self)
    }

    /// The largest actuator forces and locked-brake torques along the plan's drives under `load`, tracked as
    /// [`Plan::validate`] tracks them (no rating is checked; a drive the structure cannot take is an error).
    pub fn peaks(&self, model: &RobotModel, load: &Load) -> Result<LegPeaks, PlanError> {
        self.walk(model, &tracking(*load, f64::INFINITY))
    }

    /// Every drive in order: its time, and tracked under `opts`.
    fn walk(&self, model: &RobotModel, opts: &PathOptions) -> Result<LegPeaks, PlanError> {
        let mut pose = self.start.pose;
        let (mut total, mut peaks) = (0.0, LegPeaks::default());
        for d in self.locked_drives() {
            let bad = |problem: String| PlanError::BadStep { step: d.step, problem };
            total += seconds(model, &d).map_err(bad)?;
            let motion = track(model, &pose, &d, opts).map_err(bad)?;
            peaks = peaks.merge(&motion.peaks);
            pose = d.drive.pose;
        }
        if total > MAX_PLAN_SECONDS {
            return Err(PlanError::BadPlan(WholeProblem::TooLong { seconds: total }));
        }
        Ok(peaks)
    }
}

fn check_start(model: &RobotModel, plan: &Plan) -> Result<(), PlanError> {
    let ik = inverse_position(model, &plan.start.pose);
    if let Some(v) = ik.violations.first() {
        return Err(PlanError::BadStart(StartProblem::OutOfReach(*v)));
    }
    let ik = ik.lengths();
    let off = (0..LEGS).map(|k| (ik[k] - plan.start.lengths[k]).abs()).fold(0.0, f64::max);
    if off > START_TOLERANCE {
        return Err(PlanError::BadStart(StartProblem::Lengths { off }));
    }
    Ok(())
}

/// The last drive ends at the goal (each drive was tracked to its own pose): executing the steps takes the
/// robot to `goal.pose`, as SPEC §4 says. Without drives, the start is the goal.
fn check_goal(plan: &Plan) -> Result<(), PlanError> {
    let last = plan.locked_drives().last();
    let (step, pose, lengths) = match &last {
        Some(d) => (Some(d.step), d.drive.pose, d.drive.lengths),
        None => (None, plan.start.pose, plan.start.lengths),
    };
    let goal = &plan.goal;
    let moved = (pose.translation - goal.pose.translation).norm();
    let turned = pose.angle_to(&goal.pose);
    let off = (0..LEGS).map(|k| (lengths[k] - goal.lengths[k]).abs()).fold(0.0, f64::max);
    if moved.max(turned).max(off) <= GOAL_TOLERANCE {
        return Ok(());
    }
    Err(PlanError::BadPlan(WholeProblem::GoalMissed { step, moved, turned, lengths: off }))
}

/// The drive's time ([`super::Drive::effective_duration`]: a well-formed plan's `duration`s are from 0 to
/// [`MAX_STEP_SECONDS`]); its time at the actuator speed limits must be at most that too.
fn seconds(model: &RobotModel, d: &LockedDrive) -> Result<f64, String> {
    let fastest = model.drive_duration(&d.from, &d.drive.lengths);
    if !(fastest.is_finite() && fastest <= MAX_STEP_SECONDS) {
        return Err(format!(
            "the drive takes {fastest:.0} s at the actuator speed limits, more than {MAX_STEP_SECONDS} s"
        ));
    }
    Ok(d.seconds(model))
}

/// Tracks the drive from `pose` with its pair locked at its phi there; it must reach the drive's pose within
/// the ratings.
fn track(model: &RobotModel, pose: &Pose, d: &LockedDrive, opts: &PathOptions) -> Result<Motion, String> {
    let pair = d.pair;
    let legs = leg_states(model, pose);
    let phi = pair.locked().map(|k| legs[k].phi);
    let motion = Drive { pair, phi, from: d.from, to: d.drive.lengths, start: *pose, end: d.drive.pose };
    let [i, j] = pair.one_based();
    // Lengths outside a stroke are named as such, whatever the path to them would meet first.
    let outside = (0..LEGS).any(|k| !model.legs[k].stroke.contains(d.drive.lengths[k]));
    let checked = if outside { Err(Status::JointLimits) } else { drive(model, &motion, opts) };
    checked.map_err(|mut status| {
        if status == Status::Overload {
            // What it asks, from the same drive with the ratings off; a drive that fails without them too
            // (lengths the structure cannot take: the forces grow on the way) is the structure's failure.
            let free = PathOptions { max_use: f64::INFINITY, ..*opts };
            match drive(model, &motion, &free) {
                Ok(m) => {
                    let asks = m.peaks.limit(model).map_or(String::new(), |l| format!(": it asks {l}"));
                    return format!(
                        "with legs {i},{j} locked the plan's load (summary.load) is more than the ratings \
                         carry{asks}; plan again with `rbrps plan` and that load"
                    );
                }
                Err(other) => status = other,
            }
        }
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
