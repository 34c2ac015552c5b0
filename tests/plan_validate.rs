//! `Plan::validate`, the check of a plan read from a file before anything is sent to a rig: every plan the
//! planner makes passes it (for every objective, after a round trip through its JSON), and every damage to
//! one — a drive to lengths the structure cannot take with its locked pair, a wrong pair, a duration that is
//! not a bounded number of seconds — is refused, naming the step (or, where the damage happens to leave a
//! plan the structure can drive, accepted and confirmed by the independent simulation of `common::replay`).

mod common;

use common::region_pose;
use common::replay::replay_plan_json;
use rand::{SeedableRng, rngs::StdRng};
use rbrps::model::RobotModel;
use rbrps::plan::{MAX_STEP_SECONDS, Plan, PlanError, Step};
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
        for (k, step) in plan.steps.iter().enumerate() {
            let Step::Drive { drive } = step else { continue };
            for leg in 0..4 {
                let [lo, hi] = model().legs[leg].stroke;
                // 2 mm more (or less) on one leg, within its stroke: another pose, not the step's.
                let delta = if drive.lengths[leg] + 0.002 < hi { 0.002 } else { -0.002 };
                assert!(drive.lengths[leg] + delta > lo);
                let mut bad = plan.clone();
                let Step::Drive { drive } = &mut bad.steps[k] else { unreachable!() };
                drive.lengths[leg] += delta;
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
        for (k, step) in plan.steps.iter().enumerate() {
            let Step::Lock { lock } = step else { continue };
            for other in [[1, 2], [1, 3], [1, 4], [2, 3], [2, 4], [3, 4]] {
                if other == *lock || !matches!(plan.steps.get(k + 1), Some(Step::Drive { .. })) {
                    continue;
                }
                let mut bad = plan.clone();
                bad.steps[k] = Step::Lock { lock: other };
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

#[test]
fn durations_must_be_bounded_numbers_of_seconds() {
    let plan = &plans()[0];
    let k = plan.steps.iter().position(|s| matches!(s, Step::Drive { .. })).unwrap();
    for bad_duration in [-1.0, MAX_STEP_SECONDS + 1.0, 1e308, f64::NAN, f64::INFINITY] {
        let mut bad = plan.clone();
        let Step::Drive { drive } = &mut bad.steps[k] else { unreachable!() };
        drive.duration = Some(bad_duration);
        assert_eq!(refused_at(&bad), k + 1, "{bad_duration}");
    }
    // A longer duration than the actuators need is the operator's choice.
    let mut slow = plan.clone();
    let Step::Drive { drive } = &mut slow.steps[k] else { unreachable!() };
    drive.duration = Some(MAX_STEP_SECONDS);
    slow.validate(model()).unwrap();
    // A plan that drives for more than a day in all is refused as a whole.
    let mut long = plan.clone();
    let drive_step = long.steps[k];
    let Step::Drive { drive } = drive_step else { unreachable!() };
    let back = Step::Drive {
        drive: rbrps::plan::Drive { lengths: long.start.lengths, pose: long.start.pose, ..drive },
    };
    long.steps.truncate(k + 1);
    for _ in 0..13 {
        long.steps.extend([back, drive_step].map(|mut s| {
            if let Step::Drive { drive } = &mut s {
                drive.duration = Some(MAX_STEP_SECONDS);
            }
            s
        }));
    }
    assert!(matches!(long.validate(model()), Err(PlanError::BadPlan(_))), "{:?}", long.validate(model()));
}

#[test]
fn a_start_that_is_not_the_robots_is_refused() {
    let mut plan = plans()[0].clone();
    plan.start.lengths[2] += 1e-4;
    assert!(matches!(plan.validate(model()), Err(PlanError::BadStart(_))));
    let mut plan = plans()[0].clone();
    plan.start.pose[2] = 0.5;
    let e = plan.validate(model()).unwrap_err();
    assert!(e.to_string().starts_with("start: the start pose is out of reach"), "{e}");
}
