//! Maneuvers (paper §III): every valid maneuver is replayed by an independent step-by-step simulation,
//! and pose pairs constructed to fail each check produce exactly that status.

// Leg loops index several parallel arrays (tips, legs, lengths): indices read better than zips here.
#![allow(clippy::needless_range_loop)]

mod common;
use common::replay;

use rand::{SeedableRng, rngs::StdRng};
use rbrps::kinematics::{Pose, assembly_modes};
use rbrps::maneuver::{
    Candidate, Configuration, ManeuverOptions, Order, PathOptions, Status, best_via_pose, valid_path,
};
use rbrps::model::RobotModel;

use common::region_pose as sample;

#[test]
fn every_valid_maneuver_replays_to_the_goal_within_limits() {
    let m = RobotModel::builtin();
    let mut rng = StdRng::seed_from_u64(11);
    let mut replayed = 0;
    for _ in 0..24 {
        let (a, b) = (Configuration::at(&m, &sample(&mut rng)), Configuration::at(&m, &sample(&mut rng)));
        let man = best_via_pose(&m, &a, &b, &ManeuverOptions::default());
        for c in man.candidates.iter().filter(|c| c.status() == Status::Valid) {
            replay::candidate(&m, c, &a, &b);
            replayed += 1;
        }
        if let Some((_, best)) = man.best() {
            let min =
                man.candidates.iter().filter_map(|c| c.valid()).map(|v| v.cost).fold(f64::INFINITY, f64::min);
            assert_eq!(best.cost, min, "the best is the valid one with the lowest cost");
        }
    }
    assert!(replayed >= 10, "only {replayed} valid maneuvers to replay");
}

/// A seeded search for a valid candidate with `property`.
fn find_valid(
    m: &RobotModel,
    seed: u64,
    property: impl Fn(&Candidate, &Configuration, &Configuration) -> bool,
) -> (Candidate, Configuration, Configuration) {
    let mut rng = StdRng::seed_from_u64(seed);
    for _ in 0..400 {
        let (a, b) = (Configuration::at(m, &sample(&mut rng)), Configuration::at(m, &sample(&mut rng)));
        let man = best_via_pose(m, &a, &b, &ManeuverOptions::default());
        if let Some(c) = man.candidates.iter().find(|c| c.status() == Status::Valid && property(c, &a, &b)) {
            return (*c, a, b);
        }
    }
    panic!("no candidate with the property in 400 pairs");
}

fn recheck(
    m: &RobotModel,
    c: &Candidate,
    a: &Configuration,
    b: &Configuration,
    path: &PathOptions,
) -> Status {
    match valid_path(m, c.order, a, c.via().unwrap(), b, path) {
        Ok(_) => Status::Valid,
        Err(s) => s,
    }
}

#[test]
fn a_via_pose_in_another_assembly_mode_is_a_branch_jump() {
    let m = RobotModel::builtin();
    let (c, a, b) = find_valid(&m, 1, |_, _, _| true);
    let via = *c.via().unwrap();
    let closure = rbrps::kinematics::closure_at(&m, &via.pose, c.order.first);
    let other = assembly_modes(&m, &closure)
        .into_iter()
        .find(|x| x.pose.distance(&via.pose, 0.1) > 1e-3)
        .expect("the via lengths have another assembly mode");
    // Claim the other mode as the via pose: same lengths and locked phi, different platform pose.
    let claimed = Configuration { pose: other.pose, ..via };
    let st = valid_path(&m, c.order, &a, &claimed, &b, &PathOptions::default()).unwrap_err();
    assert_eq!(st, Status::BranchJump);
}

#[test]
fn a_stroke_exceeded_at_the_via_pose_is_joint_limits() {
    let mut m = RobotModel::builtin();
    let longer = |c: &Candidate, a: &Configuration, b: &Configuration| {
        (0..4).any(|k| c.via().unwrap().lengths[k] > a.lengths[k].max(b.lengths[k]) + 1e-3)
    };
    let (c, a, b) = find_valid(&m, 2, longer);
    let via = *c.via().unwrap();
    let k = (0..4).find(|&k| via.lengths[k] > a.lengths[k].max(b.lengths[k]) + 1e-3).unwrap();
    // A shorter actuator that still reaches start and goal but not the via pose.
    m.legs[k].stroke.max = 0.5 * (via.lengths[k] + a.lengths[k].max(b.lengths[k]));
    assert_eq!(recheck(&m, &c, &a, &b, &PathOptions::default()), Status::JointLimits);
}

#[test]
fn thick_legs_that_touch_at_the_via_pose_are_a_collision() {
    let mut m = RobotModel::builtin();
    let axes = |m: &RobotModel, p: &Pose| {
        let legs = rbrps::kinematics::leg_states(m, p);
        let mut d = [[f64::INFINITY; 4]; 4];
        for x in 0..4 {
            for y in x + 1..4 {
                let r = m.legs[x].radius + m.legs[y].radius;
                d[x][y] = rbrps::kinematics::leg_clearance(m, &legs, x, y) + r;
            }
        }
        d
    };
    let model = m.clone();
    let pick = |c: &Candidate, a: &Configuration, b: &Configuration| {
        let (da, db, dv) =
            (axes(&model, &a.pose), axes(&model, &b.pose), axes(&model, &c.via().unwrap().pose));
        let ends = da.iter().chain(&db).flatten().fold(f64::INFINITY, |x, y| x.min(*y));
        let via = dv.iter().flatten().fold(f64::INFINITY, |x, y| x.min(*y));
        via < ends - 0.0005
    };
    let (c, a, b) = find_valid(&m, 3, pick);
    let (da, db, dv) = (axes(&m, &a.pose), axes(&m, &b.pose), axes(&m, &c.via().unwrap().pose));
    let ends = da.iter().chain(&db).flatten().fold(f64::INFINITY, |x, y| x.min(*y));
    let via = dv.iter().flatten().fold(f64::INFINITY, |x, y| x.min(*y));
    for leg in &mut m.legs {
        leg.radius = 0.25 * (via + ends);
    }
    assert_eq!(recheck(&m, &c, &a, &b, &PathOptions::default()), Status::Collision);
}

#[test]
fn a_margin_below_the_threshold_is_singular() {
    let m = RobotModel::builtin();
    let (c, a, b) = find_valid(&m, 4, |_, _, _| true);
    let path = PathOptions { singular_threshold: c.valid().unwrap().min_margin + 1e-3, ..Default::default() };
    assert_eq!(recheck(&m, &c, &a, &b, &path), Status::Singular);
}

#[test]
fn lengths_the_structure_cannot_take_are_no_convergence() {
    // Joint ranges opened wide so that nothing but the kinematics can fail.
    let mut m = RobotModel::builtin();
    for leg in &mut m.legs {
        leg.stroke = [0.001, 5.0].into();
        leg.phi_range = [-10.0, 10.0];
        leg.theta_range = [-10.0, 10.0];
        leg.sphere_cone = 3.2;
        leg.radius = 1e-6;
    }
    let a = Configuration::at(&m, &m.home);
    // Leg 2 shrinks until P2 can no longer be at distance |b1 − b2| from P1 on its circle.
    let mut via = a;
    via.lengths[1] = 0.02;
    // Approaching lengths the structure cannot take passes through a singularity (the RSSR circle and
    // sphere become tangent), so with the singularity check on that is what is reported first; with it
    // off, the tracker's failure is. Near the singularity the forces grow without bound: with the robot's
    // ratings they exceed one first (`overload`), so the ratings are taken off for the rest.
    let order = Order::ALL[0];
    assert_eq!(valid_path(&m, order, &a, &via, &a, &PathOptions::default()).unwrap_err(), Status::Overload);
    m.legs.iter_mut().for_each(|l| l.ratings = Default::default());
    assert_eq!(valid_path(&m, order, &a, &via, &a, &PathOptions::default()).unwrap_err(), Status::Singular);
    let off = PathOptions { singular_threshold: 0.0, ..Default::default() };
    let st = valid_path(&m, order, &a, &via, &a, &off).unwrap_err();
    assert_eq!(st, Status::NoConvergence);
}

#[test]
fn the_papers_newton_does_not_converge_where_the_robust_solver_does() {
    // From the level home pose the phi equations see only x, y, yaw to first order (rank 3 of 4).
    let m = RobotModel::builtin();
    let a = Configuration::at(&m, &m.home);
    let b = Configuration::at(&m, &Pose::from_array([0.02, 0.01, 0.3, 0.01, 0.0, 0.02]));
    let paper = ManeuverOptions { via: rbrps::maneuver::ViaMethod::Paper, ..Default::default() };
    let p = best_via_pose(&m, &a, &b, &paper);
    let r = best_via_pose(&m, &a, &b, &ManeuverOptions::default());
    assert!(p.candidates.iter().all(|c| c.status() == Status::NoConvergence));
    assert!(r.best.is_some());
    for c in &r.candidates {
        assert_eq!(Status::ALL.iter().filter(|s| **s == c.status()).count(), 1, "one status per candidate");
    }
}
