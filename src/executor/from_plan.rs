//! Plan → trajectory: turns the steps of a plan file (SPEC §4) into the time-stamped items the executor
//! streams. A `lock` step becomes a [`TrajectoryItem::SwitchPair`]; a `drive` step becomes one
//! [`TrajectoryItem::Setpoint`] at its end lengths, timed so that no leg exceeds its actuator speed (the
//! slowest leg sets the time). One setpoint per drive is exact: the executor interpolates linearly between
//! setpoints once per controller cycle, and a drive is linear in length space. Item `k` of the trajectory
//! is step `k` of the plan.
//!
//! Knows the plan format and the model's stroke and speeds; knows nothing of iceoryx2, the controller or
//! the command line. Pure: no clock, no I/O.

use super::{Trajectory, TrajectoryItem};
use crate::kinematics::{Closure, LockedPair, NewtonOptions, Pose, leg_states};
use crate::model::{LEGS, RobotModel};
use crate::plan::{Plan, Step};

/// Largest difference, metres, between `start.lengths` and the inverse kinematics of `start.pose`.
pub const START_TOLERANCE: f64 = 1e-6;

/// Why a plan cannot be turned into a trajectory. Steps are numbered from 1, as in the plan file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    #[error("start: {0}")]
    BadStart(String),
    #[error("step {step}: {problem}")]
    BadStep { step: usize, problem: String },
}

/// The trajectory that executes `plan` on `model` at the actuator speed limits (or slower, where the plan
/// asks for a longer `duration`).
pub fn trajectory_from_plan(model: &RobotModel, plan: &Plan) -> Result<Trajectory, TrajectoryError> {
    check_start(model, plan)?;
    if !matches!(plan.steps.first(), Some(Step::Lock { .. })) {
        let problem = "the first step must lock a pair (all brakes are locked when a plan starts)";
        return Err(TrajectoryError::BadStep { step: 1, problem: problem.into() });
    }
    let mut lengths = plan.start.lengths;
    let mut t_s = 0.0;
    let mut items = Vec::with_capacity(plan.steps.len());
    for (k, step) in plan.steps.iter().enumerate() {
        let bad = |problem: String| TrajectoryError::BadStep { step: k + 1, problem };
        items.push(match step {
            Step::Lock { lock } => TrajectoryItem::SwitchPair { pair: pair_of(*lock).map_err(bad)? },
            Step::Drive { drive } => {
                check_lengths(model, &drive.lengths).map_err(bad)?;
                let fastest = model.drive_duration(&lengths, &drive.lengths);
                let wanted = drive.duration.filter(|d| d.is_finite() && *d >= fastest * (1.0 - 1e-9));
                t_s += wanted.unwrap_or(fastest).max(fastest);
                lengths = drive.lengths;
                TrajectoryItem::Setpoint { t_s, lengths }
            }
        });
    }
    Ok(items)
}

/// The pair of a `lock` step (1-based legs).
pub fn pair_of(lock: [usize; 2]) -> Result<LockedPair, String> {
    let ok = lock.iter().all(|l| (1..=LEGS).contains(l));
    ok.then(|| LockedPair::new(lock[0] - 1, lock[1] - 1))
        .flatten()
        .ok_or_else(|| format!("lock {lock:?} needs two different legs from 1 to {LEGS}"))
}

/// The platform pose for `lengths` (e.g. the measured ones at the end) with the plan's last locked pair,
/// by forward kinematics seeded at the pose of the last drive step (whose locked legs keep the phi they
/// have there). `None` without a lock step or when Newton does not converge.
pub fn pose_by_fk(model: &RobotModel, plan: &Plan, lengths: &[f64; LEGS]) -> Option<Pose> {
    let mut pair: Option<LockedPair> = None;
    let mut seed = Pose::from_array(plan.start.pose);
    for step in &plan.steps {
        match step {
            Step::Lock { lock } => pair = pair_of(*lock).ok(),
            Step::Drive { drive } => seed = Pose::from_array(drive.pose),
        }
    }
    let pair = pair?;
    let legs = leg_states(model, &seed);
    let phi = pair.locked().map(|k| legs[k].phi);
    let closure = Closure { pair, phi, lengths: *lengths };
    closure.solve_near(model, &seed, &NewtonOptions::default()).ok().map(|s| s.pose)
}

fn check_lengths(model: &RobotModel, lengths: &[f64; LEGS]) -> Result<(), String> {
    for (k, l) in lengths.iter().enumerate() {
        let [lo, hi] = model.legs[k].stroke;
        if !l.is_finite() || !(lo..=hi).contains(l) {
            return Err(format!("length {l} m of leg {} is outside its stroke [{lo}, {hi}] m", k + 1));
        }
    }
    Ok(())
}

fn check_start(model: &RobotModel, plan: &Plan) -> Result<(), TrajectoryError> {
    let bad = |m: String| TrajectoryError::BadStart(m);
    check_lengths(model, &plan.start.lengths).map_err(bad)?;
    let pose = Pose::from_array(plan.start.pose);
    if !pose.is_finite() {
        return Err(bad("the start pose is not finite".into()));
    }
    let ik = leg_states(model, &pose).map(|l| l.length);
    let off = (0..LEGS).map(|k| (ik[k] - plan.start.lengths[k]).abs()).fold(0.0, f64::max);
    if off > START_TOLERANCE {
        let msg =
            format!("the lengths differ by {:.3} mm from those of the start pose for this model", off * 1e3);
        return Err(bad(msg));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maneuver::Configuration;
    use crate::plan::{Drive, FORMAT, PlanConfiguration};

    fn plan_from(model: &RobotModel, steps: Vec<Step>) -> Plan {
        let start = PlanConfiguration::from(&Configuration::at(model, &model.home));
        Plan {
            format: FORMAT.into(),
            start,
            goal: start,
            steps,
            cost: 0.0,
            duration: None,
            summary: None,
            model_hash: None,
        }
    }

    fn drive(lengths: [f64; 4], duration: Option<f64>) -> Step {
        Step::Drive { drive: Drive { lengths, pose: [0.0; 6], duration } }
    }

    fn home_plus(model: &RobotModel, d: [f64; 4]) -> [f64; 4] {
        let home = Configuration::at(model, &model.home).lengths;
        std::array::from_fn(|k| home[k] + d[k])
    }

    fn setpoints(t: &Trajectory) -> Vec<(f64, [f64; 4])> {
        t.iter()
            .filter_map(|i| match i {
                TrajectoryItem::Setpoint { t_s, lengths } => Some((*t_s, *lengths)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn timing_respects_every_speed_limit_and_the_slowest_leg_sets_it() {
        let mut model = RobotModel::builtin();
        model.legs[2].speed = 0.005;
        let a = home_plus(&model, [0.01, -0.004, 0.004, 0.0]);
        let b = home_plus(&model, [-0.01, 0.0, 0.0, 0.02]);
        let plan = plan_from(&model, vec![Step::Lock { lock: [1, 2] }, drive(a, None), drive(b, Some(0.01))]);
        let t = trajectory_from_plan(&model, &plan).unwrap();
        let mut prev = (0.0, plan.start.lengths);
        for (t_s, l) in setpoints(&t) {
            let dt = t_s - prev.0;
            let rates: Vec<f64> =
                (0..4).map(|k| (l[k] - prev.1[k]).abs() / dt / model.legs[k].speed).collect();
            assert!(rates.iter().all(|r| *r <= 1.0 + 1e-9), "{rates:?}");
            assert!(rates.iter().any(|r| (*r - 1.0).abs() < 1e-9), "no leg at its limit: {rates:?}");
            prev = (t_s, l);
        }
        // Leg 3 (0.004 m at 0.005 m/s) is slower than leg 1 (0.01 m at 0.02 m/s).
        assert!((setpoints(&t)[0].0 - 0.8).abs() < 1e-12);
    }

    #[test]
    fn a_longer_duration_in_the_plan_is_kept() {
        let model = RobotModel::builtin();
        let a = home_plus(&model, [0.002, 0.0, 0.0, 0.0]);
        let plan = plan_from(&model, vec![Step::Lock { lock: [3, 4] }, drive(a, Some(2.5))]);
        assert_eq!(setpoints(&trajectory_from_plan(&model, &plan).unwrap())[0].0, 2.5);
    }

    #[test]
    fn one_switch_per_lock_in_order_and_the_end_lengths_are_the_goal() {
        let model = RobotModel::builtin();
        let a = home_plus(&model, [0.003, -0.002, 0.001, 0.0]);
        let b = home_plus(&model, [0.001, 0.002, -0.003, 0.004]);
        let steps = vec![
            Step::Lock { lock: [1, 2] },
            drive(a, None),
            Step::Lock { lock: [3, 4] },
            drive(b, None),
            Step::Lock { lock: [1, 4] },
        ];
        let t = trajectory_from_plan(&model, &plan_from(&model, steps.clone())).unwrap();
        assert_eq!(t.len(), steps.len());
        let pairs: Vec<[usize; 2]> = t
            .iter()
            .filter_map(|i| match i {
                TrajectoryItem::SwitchPair { pair } => Some(pair.one_based()),
                _ => None,
            })
            .collect();
        assert_eq!(pairs, vec![[1, 2], [3, 4], [1, 4]]);
        assert_eq!(setpoints(&t).last().unwrap().1, b);
    }

    #[test]
    fn bad_plans_name_the_step() {
        let model = RobotModel::builtin();
        let ok = home_plus(&model, [0.0; 4]);
        let out = home_plus(&model, [0.0, 0.2, 0.0, 0.0]);
        let cases = [
            (vec![drive(ok, None)], 1),
            (vec![Step::Lock { lock: [1, 2] }, drive(out, None)], 2),
            (vec![Step::Lock { lock: [1, 2] }, drive([f64::NAN; 4], None)], 2),
            (vec![Step::Lock { lock: [1, 2] }, Step::Lock { lock: [2, 2] }], 2),
            (vec![Step::Lock { lock: [0, 5] }], 1),
        ];
        for (steps, at) in cases {
            match trajectory_from_plan(&model, &plan_from(&model, steps.clone())) {
                Err(TrajectoryError::BadStep { step, problem }) => assert_eq!(step, at, "{problem}"),
                other => panic!("{steps:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn forward_kinematics_from_the_goal_lengths_finds_the_goal_pose_and_sees_a_length_error() {
        let model = RobotModel::builtin();
        let h = model.home.to_array();
        let goal = Configuration::at(&model, &Pose::from_array([h[0] + 0.004, h[1], h[2], 0.0, 0.01, 0.02]));
        let step = Step::Drive {
            drive: Drive { lengths: goal.lengths, pose: goal.pose.to_array(), duration: None },
        };
        let plan = plan_from(&model, vec![Step::Lock { lock: [1, 3] }, step]);
        let found = pose_by_fk(&model, &plan, &goal.lengths).unwrap();
        assert!((found.translation - goal.pose.translation).norm() < 1e-9);
        assert!(found.angle_to(&goal.pose) < 1e-9);
        let mut off = goal.lengths;
        off[1] += 1e-3;
        let moved = pose_by_fk(&model, &plan, &off).unwrap();
        assert!((moved.translation - goal.pose.translation).norm() > 1e-4, "a 1 mm length error went unseen");
        assert!(pose_by_fk(&model, &plan_from(&model, vec![]), &goal.lengths).is_none());
    }

    #[test]
    fn a_start_that_does_not_fit_the_model_is_refused() {
        let model = RobotModel::builtin();
        let mut plan = plan_from(&model, vec![Step::Lock { lock: [1, 2] }]);
        assert!(trajectory_from_plan(&model, &plan).is_ok());
        plan.start.lengths[3] += 1e-4;
        let e = trajectory_from_plan(&model, &plan).unwrap_err();
        assert!(matches!(e, TrajectoryError::BadStart(_)), "{e}");
        assert!(e.to_string().starts_with("start:"), "{e}");
    }
}
