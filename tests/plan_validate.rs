//! `Plan::validate`, the check of a plan read from a file before anything is sent to a rig: every plan the
//! planner makes passes it (for every objective, after a round trip through its JSON), and every damage to
//! one — a drive to lengths the structure cannot take with its locked pair, a wrong pair, a duration that is
//! not a bounded number of seconds (refused already as the plan is made or read) — is refused, naming the step (or, where the damage happens to leave a
//! plan the structure can drive, accepted and confirmed by the independent simulation of `common::replay`).

mod common;

use common::region_pose;
use common::replay::replay_plan_json;
use rand::{SeedableRng, rngs::StdRng};
use rbrps::kinematics::LockedPair;
use rbrps::model::RobotModel;
use rbrps::plan::{Drive, MAX_STEP_SECONDS, Plan, PlanError, Step};
use rbrps::roadmap::{BuildOptions, Objective, QueryOptions, Roadmap, build, query};
use std::sync::OnceLock;

fn model() -> &'static RobotModel {
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(RobotModel::builtin)
}

fn roadmap() -> &'static Roadmap {
    static R: OnceLock<Roadmap> = OnceLock::new();
    R.get_or_init(|| {
        build(model(), &BuildOptions { samples: 30, seed: 5, ..BuildOptions::paper(model()) }, &|_, _| {})
            .unwrap()
    })
}

/// Plans between random poses of the sampling box, for every objective, read back from their JSON.
fn plans() -> &'static Vec<Plan> {
    static P: OnceLock<Vec<Plan>> = OnceLock::new();
    P.get_or_init(|| {
        let mut rng = StdRng::seed_from_u64(41);
        let mut plans = Vec::new();
        for _ in 0..5 {
            let (a, b) = (region_pose(&mut rng), region_pose(&mut rng));
            for objective in Objective::ALL {
                let opts = QueryOptions { objective, ..QueryOptions::default() };
                let Ok(route) = query(model(), roadmap(), &a, &b, &opts) else { continue };
                let plan = Plan::from_route(model(), &a, &b, &route);
                plans.push(Plan::from_json(&plan.to_json()).unwrap());
            }
        }
        assert!(plans.len() >= 15, "only {} plans", plans.len());
        plans
    })
}

fn refused_at(plan: &Plan) -> usize {
    match plan.validate(model()) {
        Err(PlanError::BadStep { step, .. }) => step,
        other => panic!("not refused at a step: {other:?}"),
    }
}

#[test]
fn every_plan_the_planner_makes_is_valid() {
    for plan in plans() {
        plan.validate(model()).unwrap_or_else(|e| panic!("{e}: {}", plan.to_json()));
    }
}

#[test]
fn a_drive_the_structure_cannot_take_is_refused_at_its_step() {
    let mut checked = 0;
    for plan in plans() {
        for (k, step) in plan.steps().iter().enumerate() {
            let Step::Drive { drive } = step else { continue };
            for leg in 0..4 {
                let [lo, hi] = model().legs[leg].stroke;
                // 2 mm more (or less) on one leg, within its stroke: another pose, not the step's.
                let delta = if drive.lengths[leg] + 0.002 < hi { 0.002 } else { -0.002 };
                assert!(drive.lengths[leg] + delta > lo);
                let bad = edited(plan, k, |drive| drive.lengths[leg] += delta).unwrap();
                assert_eq!(refused_at(&bad), k + 1, "leg {} of step {}", leg + 1, k + 1);
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "{checked}");
}

#[test]
fn a_wrong_locked_pair_is_refused_before_the_drive_it_would_take() {
    let (mut checked, mut accepted) = (0, 0);
    for plan in plans() {
        for (k, step) in plan.steps().iter().enumerate() {
            let Step::Lock { lock } = step else { continue };
            for other in LockedPair::ALL {
                if other == *lock || !matches!(plan.steps().get(k + 1), Some(Step::Drive { .. })) {
                    continue;
                }
                let mut steps = plan.steps().to_vec();
                steps[k] = Step::Lock { lock: other };
                let bad = plan.with_steps(steps).unwrap();
                if bad.validate(model()).is_ok() {
                    // Rarely the other pair's legs keep their phi along this drive too (the via pose of a
                    // maneuver can leave a third leg's plane unchanged): then the structure does take it,
                    // which the independent simulation confirms.
                    replay_plan_json(model(), &bad.to_json());
                    accepted += 1;
                    continue;
                }
                assert!(refused_at(&bad) > k + 1, "lock {other:?} at step {}", k + 1);
                checked += 1;
            }
        }
    }
    assert!(checked > 30 && accepted * 20 < checked, "{checked} swaps, {accepted} physically valid");
}

/// The plan with drive step `k` (0-based) changed by `change`, checked as a plan is.
fn edited(plan: &Plan, k: usize, change: impl FnOnce(&mut Drive)) -> Result<Plan, PlanError> {
    let mut steps = plan.steps().to_vec();
    let Step::Drive { drive } = &mut steps[k] else { panic!("step {} is not a drive", k + 1) };
    change(drive);
    plan.with_steps(steps)
}

#[test]
fn durations_must_be_bounded_numbers_of_seconds() {
    let plan = &plans()[0];
    let k = plan.steps().iter().position(|s| matches!(s, Step::Drive { .. })).unwrap();
    for bad_duration in [-1.0, MAX_STEP_SECONDS + 1.0, 1e308, f64::NAN, f64::INFINITY] {
        // Refused as a plan is made, and as its file is read.
        let made = edited(plan, k, |drive| drive.duration = Some(bad_duration));
        assert!(
            matches!(made, Err(PlanError::BadStep { step, .. }) if step == k + 1),
            "{bad_duration}: {made:?}"
        );
        if bad_duration.is_finite() {
            let mut json: serde_json::Value = serde_json::from_str(&plan.to_json()).unwrap();
            json["steps"][k]["drive"]["duration"] = bad_duration.into();
            let read = Plan::from_json(&json.to_string());
            assert!(matches!(read, Err(PlanError::BadStep { step, .. }) if step == k + 1), "{read:?}");
        }
    }
    // A longer duration than the actuators need is the operator's choice.
    edited(plan, k, |drive| drive.duration = Some(MAX_STEP_SECONDS)).unwrap().validate(model()).unwrap();
    // A plan that drives for more than a day in all is refused as a whole.
    let Step::Drive { drive } = plan.steps()[k] else { unreachable!() };
    let slow =
        |lengths, pose| Step::Drive { drive: Drive { lengths, pose, duration: Some(MAX_STEP_SECONDS) } };
    let mut steps = plan.steps()[..=k].to_vec();
    for _ in 0..13 {
        steps.extend([slow(plan.start.lengths, plan.start.pose), slow(drive.lengths, drive.pose)]);
    }
    let long = plan.with_steps(steps).unwrap();
    assert!(matches!(long.validate(model()), Err(PlanError::BadPlan(_))), "{:?}", long.validate(model()));
}

#[test]
fn a_plan_file_is_read_only_when_well_formed_naming_the_step() {
    let plan = &plans()[0];
    let json: serde_json::Value = serde_json::from_str(&plan.to_json()).unwrap();
    let k = plan.steps().iter().position(|s| matches!(s, Step::Drive { .. })).unwrap();
    let damaged = |change: &dyn Fn(&mut serde_json::Value)| {
        let mut j = json.clone();
        change(&mut j);
        Plan::from_json(&j.to_string())
    };
    let step_of = |r: Result<Plan, PlanError>| match r {
        Err(PlanError::BadStep { step, problem }) => (step, problem),
        other => panic!("not refused at a step: {other:?}"),
    };
    for lock in [[2, 2], [0, 3], [1, 5]] {
        let (step, problem) = step_of(damaged(&|j| j["steps"][0]["lock"] = serde_json::json!(lock)));
        assert_eq!(step, 1);
        assert!(problem.contains(&format!("{lock:?}")), "{problem}");
    }
    let (step, problem) = step_of(damaged(&|j| {
        j["steps"].as_array_mut().unwrap().remove(0);
    }));
    assert_eq!(step, k, "{problem}");
    assert!(problem.starts_with("a drive before any lock step"), "{problem}");
    let other = damaged(&|j| j["format"] = "rbrps-plan/0".into());
    assert!(matches!(other, Err(PlanError::Foreign(f)) if f == "rbrps-plan/0"));
    // What is read is what was written (poses to the last bits of their angles).
    let back = Plan::from_json(&plan.to_json()).unwrap();
    assert_eq!(back.steps().len(), plan.steps().len());
    for (a, b) in back.steps().iter().zip(plan.steps()) {
        match (a, b) {
            (Step::Lock { lock: x }, Step::Lock { lock: y }) => assert_eq!(x, y),
            (Step::Drive { drive: x }, Step::Drive { drive: y }) => {
                assert_eq!((x.lengths, x.duration), (y.lengths, y.duration));
                assert!(x.pose.distance(&y.pose, 0.1) < 1e-12);
            }
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn a_start_that_is_not_the_robots_is_refused() {
    let mut plan = plans()[0].clone();
    plan.start.lengths[2] += 1e-4;
    assert!(matches!(plan.validate(model()), Err(PlanError::BadStart(_))));
    let mut plan = plans()[0].clone();
    plan.start.pose.translation.z = 0.5;
    let e = plan.validate(model()).unwrap_err();
    assert!(e.to_string().starts_with("start: the start pose is out of reach"), "{e}");
}
