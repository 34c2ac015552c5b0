//! `Plan::validate`, the check of a plan read from a file before anything is sent to a rig: every plan the
//! planner makes passes it (for every objective, after a round trip through its JSON), and every damage to
//! one — a drive to lengths the structure cannot take with its locked pair, a wrong pair, a duration that is
//! not a bounded number of seconds (refused already as the plan is made or read), a goal its steps do not
//! reach, a step that is both a lock and a drive or neither, no robot named — is refused, naming the step
//! (or, where the damage happens to leave a plan the structure can drive, accepted and confirmed by the
//! independent simulation of `common::replay`). And one timing rule: validation, playback and the
//! executor's trajectory give every drive the same time.

mod common;

use common::region_pose;
use common::replay::replay_plan_json;
use rand::{SeedableRng, rngs::StdRng};
use rbrps::executor::{TrajectoryItem, trajectory_from_plan};
use rbrps::kinematics::LockedPair;
use rbrps::kinematics::PoseTracker;
use rbrps::maneuver::Configuration;
use rbrps::model::RobotModel;
use rbrps::plan::playback::play_back;
use rbrps::plan::{Drive, MAX_STEP_SECONDS, Plan, PlanError, Step, WholeProblem};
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
                let [lo, hi] = model().legs[leg].stroke.to_array();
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

/// The plan's JSON with `change` applied, read back.
fn read_edited(plan: &Plan, change: impl FnOnce(&mut serde_json::Value)) -> Result<Plan, PlanError> {
    let mut json: serde_json::Value = serde_json::from_str(&plan.to_json()).unwrap();
    change(&mut json);
    Plan::from_json(&json.to_string())
}

#[test]
fn a_goal_the_steps_do_not_reach_is_refused() {
    for plan in plans().iter().take(6) {
        // The goal moved by 1 mm, or turned by 1 mrad: the steps still end where they did.
        for (k, delta) in [(0, 1e-3), (2, -1e-3), (5, 1e-3)] {
            let bad = read_edited(plan, |j| {
                let v = j["goal"]["pose"][k].as_f64().unwrap();
                j["goal"]["pose"][k] = (v + delta).into();
            })
            .unwrap();
            match bad.validate(model()) {
                Err(PlanError::BadPlan(WholeProblem::GoalMissed { step, moved, turned, .. })) => {
                    let last = plan.locked_drives().last().unwrap().step;
                    assert_eq!(step, Some(last));
                    assert!((moved.max(turned) - 1e-3).abs() < 1e-6, "{moved} m, {turned} rad");
                }
                other => panic!("goal pose {k} off by {delta}: {other:?}"),
            }
        }
        // The goal's lengths edited alone are refused too.
        let bad = read_edited(plan, |j| j["goal"]["lengths"][1] = 0.3.into()).unwrap();
        let e = bad.validate(model()).unwrap_err();
        assert!(
            e.to_string().starts_with("the goal is not where the steps end: the last drive (step"),
            "{e}"
        );
    }
}

#[test]
fn a_plan_without_steps_is_valid_only_where_its_start_is_its_goal() {
    let plan = &plans()[0];
    let empty = plan.with_steps(Vec::new()).unwrap();
    let e = empty.validate(model()).unwrap_err();
    assert!(matches!(e, PlanError::BadPlan(WholeProblem::GoalMissed { step: None, .. })), "{e:?}");
    assert!(e.to_string().starts_with("the plan has no drive, but its start is "), "{e}");
    let mut still = empty.clone();
    still.goal = still.start;
    still.validate(model()).unwrap();
    assert_eq!(still.drive_time(model()), 0.0);
    assert!(trajectory_from_plan(model(), &still).is_empty());
    // Lock steps alone do not move the robot either.
    let Some(Step::Lock { lock }) = plan.steps().first().copied() else { panic!("a plan starts locking") };
    let locks_only = still.with_steps(vec![Step::Lock { lock }]).unwrap();
    locks_only.validate(model()).unwrap();
    assert!(plan.with_steps(vec![Step::Lock { lock }]).unwrap().validate(model()).is_err());
}

#[test]
fn a_step_is_a_lock_or_a_drive_never_both_and_never_neither() {
    let plan = &plans()[0];
    let k = plan.steps().iter().position(|s| matches!(s, Step::Drive { .. })).unwrap();
    let both = read_edited(plan, |j| j["steps"][k]["lock"] = serde_json::json!([1, 2]));
    assert!(
        matches!(&both, Err(PlanError::BadStep { step, problem }) if *step == k + 1
            && problem.contains("both \"lock\" and \"drive\"")),
        "{both:?}"
    );
    let both = read_edited(plan, |j| j["steps"][0]["drive"] = j["steps"][k]["drive"].clone());
    assert!(matches!(&both, Err(PlanError::BadStep { step: 1, .. })), "{both:?}");
    let neither = read_edited(plan, |j| j["steps"][k] = serde_json::json!({"pause": 1}));
    assert!(
        matches!(&neither, Err(PlanError::BadStep { step, problem }) if *step == k + 1
            && problem.contains("neither")),
        "{neither:?}"
    );
}

#[test]
fn an_empty_or_broken_file_is_named_plainly() {
    for text in ["", "  \n\t"] {
        assert_eq!(Plan::from_json(text), Err(PlanError::Empty));
    }
    let e = Plan::from_json("{\"format\": \"rbrps-plan/1\",\n \"start\": [").unwrap_err();
    assert!(matches!(&e, PlanError::Corrupt { line: 2, .. }), "{e:?}");
    let e = read_edited(&plans()[0], |j| {
        j.as_object_mut().unwrap().remove("goal");
    })
    .unwrap_err();
    assert!(matches!(&e, PlanError::Corrupt { reason, .. } if reason == "missing field `goal`"), "{e:?}");
}

#[test]
fn a_plan_is_for_the_robot_it_names_and_one_that_names_none_only_when_asked() {
    let plan = &plans()[0];
    plan.check_robot(model(), false).unwrap();
    let mut none = plan.clone();
    none.model_hash = None;
    assert_eq!(none.check_robot(model(), false), Err(PlanError::NoRobot));
    none.check_robot(model(), true).unwrap();
    // Written without the key, and read back without it.
    let back = Plan::from_json(&none.to_json()).unwrap();
    assert_eq!(back.check_robot(model(), false), Err(PlanError::NoRobot));
    let mut other = plan.clone();
    other.model_hash = Some("0123456789abcdef".repeat(4));
    let e = other.check_robot(model(), false).unwrap_err();
    assert!(matches!(&e, PlanError::OtherRobot { plan, .. } if plan == "0123456789ab"), "{e:?}");
}

#[test]
fn validation_playback_and_the_executor_give_every_drive_one_time() {
    // Two drives from home and back, the first asking for less time than the actuators need, the second
    // for more: both take the longer of the two everywhere.
    let m = model();
    let home = Configuration::at(m, &m.home);
    let pair = LockedPair::from_one_based([1, 2]).unwrap();
    // Where the structure goes with legs 1,2 locked and 4 mm more on legs 3 and 4.
    let lengths = std::array::from_fn(|k| home.lengths[k] + if k < 2 { 0.0 } else { 0.004 });
    let away = Configuration::at(m, &PoseTracker::new(m, &m.home).follow(m, pair, lengths).unwrap());
    let plan = Plan::new(
        (&home).into(),
        (&home).into(),
        vec![
            Step::Lock { lock: pair },
            Step::Drive { drive: Drive { lengths: away.lengths, pose: away.pose, duration: Some(0.01) } },
            Step::Drive { drive: Drive { lengths: home.lengths, pose: home.pose, duration: Some(2.5) } },
        ],
        0.0,
    )
    .unwrap();
    plan.validate(m).unwrap();
    let fastest = m.drive_duration(&home.lengths, &away.lengths);
    assert!(fastest > 0.1, "a drive the actuators need {fastest} s for");
    let times: Vec<f64> = plan.locked_drives().map(|d| d.seconds(m)).collect();
    assert_eq!(times, vec![fastest, 2.5]);
    assert_eq!(plan.drive_time(m), fastest + 2.5);
    // Playback (what the recordings show) takes the actuators' time for the drive that is too fast.
    let played = play_back(m, &plan).unwrap();
    let spans: Vec<f64> = played.events.iter().skip(1).map(|e| e.end - e.start).collect();
    assert!((spans[0] - fastest).abs() < 1e-12 && (spans[1] - 2.5).abs() < 1e-12, "{spans:?}");
    assert!((played.duration - plan.drive_time(m)).abs() < 1e-12);
    let ends: Vec<f64> = trajectory_from_plan(m, &plan)
        .iter()
        .filter_map(|i| match i {
            TrajectoryItem::Setpoint { t_s, .. } => Some(*t_s),
            TrajectoryItem::SwitchPair { .. } => None,
        })
        .collect();
    assert!((ends[0] - fastest).abs() < 1e-12 && (ends[1] - fastest - 2.5).abs() < 1e-12, "{ends:?}");
}
