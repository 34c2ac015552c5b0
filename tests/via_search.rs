//! The default via-pose search (the limits are part of the via-pose problem): where the first via pose breaks
//! a limit but another point of its family does not, the candidate is valid, and its maneuver replays in the
//! independent simulation; over random pairs it finds a valid maneuver wherever `--family` does (allowing a
//! few misses, reported); every via pose it returns solves the via equations and is within the limits.

mod common;
use common::{region_pose as sample, replay};

use proptest::prelude::*;
use rand::{SeedableRng, rngs::StdRng};
use rbrps::kinematics::{Pose, inverse_position, leg_states};
use rbrps::maneuver::{
    Candidate, Configuration, ManeuverOptions, Order, Status, ViaSearch, ViaTarget, best_via_pose, candidate,
    valid_path,
};
use rbrps::model::RobotModel;

fn options(search: ViaSearch) -> ManeuverOptions {
    ManeuverOptions { search, ..Default::default() }
}

/// The largest residual of the four via equations at `pose` (radians).
fn via_residual(m: &RobotModel, pose: &Pose, t: &ViaTarget) -> f64 {
    let legs = leg_states(m, pose);
    (0..4).map(|k| rbrps::kinematics::wrap_angle(legs[k].phi - t.phi[k]).abs()).fold(0.0, f64::max)
}

/// Seeded pairs and orders whose first via pose (the search of before, `Local`) gives a valid maneuver.
fn first_point_valid(
    m: &RobotModel,
    seed: u64,
) -> impl Iterator<Item = (Candidate, Configuration, Configuration)> + '_ {
    let mut rng = StdRng::seed_from_u64(seed);
    let pairs = std::iter::repeat_with(move || (sample(&mut rng), sample(&mut rng))).take(300);
    pairs.flat_map(move |(a, b)| {
        let (a, b) = (Configuration::at(m, &a), Configuration::at(m, &b));
        Order::ALL.into_iter().filter_map(move |o| {
            let c = candidate(m, o, &a, &b, &options(ViaSearch::Local));
            c.valid().is_some().then_some((c, a, b))
        })
    })
}

#[test]
fn a_first_via_pose_beyond_a_stroke_moves_within_its_family() {
    // Shorten one actuator so that it still reaches start and goal but not the first via pose: the first
    // via pose alone then breaks the stroke, the default finds another via pose of the family.
    let base = RobotModel::builtin();
    let (c, a, b, k) = first_point_valid(&base, 21)
        .find_map(|(c, a, b)| {
            let via = c.valid().unwrap().via;
            let k = (0..4).find(|&k| via.lengths[k] > a.lengths[k].max(b.lengths[k]) + 2e-3)?;
            Some((c, a, b, k))
        })
        .expect("a first via pose that needs a longer leg than start and goal");
    let via = c.valid().unwrap().via;
    let mut m = base.clone();
    m.legs[k].stroke.max = 0.5 * (via.lengths[k] + a.lengths[k].max(b.lengths[k]));
    let before = candidate(&m, c.order, &a, &b, &options(ViaSearch::Local));
    assert_eq!(before.status(), Status::JointLimits, "the first via pose breaks the shortened stroke");
    let found = candidate(&m, c.order, &a, &b, &ManeuverOptions::default());
    eprintln!("stroke case: leg{} {:?}", k + 1, found.search);
    assert_eq!(found.status(), Status::Valid, "a family point is within the shortened stroke");
    let v = found.valid().unwrap();
    assert!(v.via.lengths[k] <= m.legs[k].stroke.max, "the via pose is within the shortened stroke");
    assert!(found.search.points >= 1 && found.search.within_limits >= 1);
    replay::candidate(&m, &found, &a, &b);
}

/// The via pose tilted the other way (roll and pitch negated): it keeps every tip's horizontal position, so
/// it solves the same via equations on a robot whose platform anchors lie in the platform's plane.
fn mirrored(p: &Pose) -> Pose {
    let [x, y, z, roll, pitch, yaw] = p.to_array();
    Pose::from_array([x, y, z, -roll, -pitch, yaw])
}

#[test]
fn a_first_via_pose_beyond_two_strokes_at_every_height_moves_along_its_family() {
    // A case where the first via pose V and its mirror M both give valid maneuvers; then one leg that V
    // needs longer than M and the ends is shortened, and one that V needs shorter is lengthened, each to
    // halfway. Raising or lowering V lengthens or shortens both legs, so no height of V is within the
    // limits; M still is, and its path too (strokes are convex, the lengths are interpolated linearly).
    let base = RobotModel::builtin();
    let found_case = first_point_valid(&base, 24).find_map(|(c, a, b)| {
        let v = c.valid().unwrap().via;
        let t = ViaTarget::new(&c.order, &a.phi, &b.phi);
        let m = Configuration::at(&base, &mirrored(&v.pose));
        let ok = via_residual(&base, &m.pose, &t) < 1e-9
            && inverse_position(&base, &m.pose).within_limits()
            && valid_path(&base, c.order, &a, &m, &b, &Default::default()).is_ok();
        let others = |k: usize| [a.lengths[k], b.lengths[k], m.lengths[k]];
        let hi = |k: usize| others(k).into_iter().fold(f64::NEG_INFINITY, f64::max);
        let lo = |k: usize| others(k).into_iter().fold(f64::INFINITY, f64::min);
        let long = (0..4).find(|&k| v.lengths[k] > hi(k) + 2e-3)?;
        let short = (0..4).find(|&k| v.lengths[k] < lo(k) - 2e-3)?;
        ok.then(|| {
            (
                c,
                a,
                b,
                [(long, 0.5 * (v.lengths[long] + hi(long))), (short, 0.5 * (v.lengths[short] + lo(short)))],
            )
        })
    });
    let (c, a, b, [(long, max), (short, min)]) = found_case.expect("a case with a valid mirror");
    let mut model = base.clone();
    model.legs[long].stroke.max = max;
    model.legs[short].stroke.min = min;
    let before = candidate(&model, c.order, &a, &b, &options(ViaSearch::Local));
    assert_eq!(before.status(), Status::JointLimits, "the first via pose breaks the strokes");
    let found = candidate(&model, c.order, &a, &b, &ManeuverOptions::default());
    eprintln!("two strokes: legs {} {}: {:?}", long + 1, short + 1, found.search);
    assert_eq!(found.status(), Status::Valid, "a family point is within both strokes");
    assert!(found.search.points >= 2, "found beyond the first point");
    assert!(inverse_position(&model, &found.valid().unwrap().via.pose).within_limits());
    replay::candidate(&model, &found, &a, &b);
}

/// How far the phi of released leg `k` goes beyond the hull of its values at both ends of a motion
/// (radians, above and below), as the independent simulation drives it.
fn phi_overshoot(
    m: &RobotModel,
    pair: rbrps::kinematics::LockedPair,
    k: usize,
    from: &Configuration,
    to: &Configuration,
) -> (f64, f64) {
    let rel = |p: &Pose| rbrps::kinematics::wrap_angle(leg_states(m, p)[k].phi - from.phi[k]);
    let end = rel(&to.pose);
    let (mut hi, mut lo) = (0.0f64, 0.0f64);
    replay::Limits(m).drive_visiting(&from.pose, pair, &from.lengths, &to.lengths, 300, |p| {
        hi = hi.max(rel(p));
        lo = lo.min(rel(p));
    });
    (hi - end.max(0.0), end.min(0.0) - lo)
}

#[test]
fn a_path_beyond_a_phi_range_moves_within_the_family() {
    // Narrow one released leg's phi range so that it still holds start, goal and the via pose (whose phi
    // are start or goal values) but not the first via pose's path, which swings that leg's plane beyond
    // both ends: the first via pose alone then fails, the default finds a family point whose path does not.
    // Without the ratings: the case is about the phi range, and the robot's own weight near a singularity
    // would discard (`overload`) the first such case the search finds with them.
    let mut base = RobotModel::builtin();
    base.legs.iter_mut().for_each(|l| l.ratings = Default::default());
    for (c, a, b) in first_point_valid(&base, 22) {
        let via = c.valid().unwrap().via;
        let motions = [(c.order.first, a, via), (c.order.second, via, b)];
        for (pair, from, to) in motions {
            for k in pair.released() {
                let (over, under) = phi_overshoot(&base, pair, k, &from, &to);
                if over.max(under) < 4e-3 {
                    continue;
                }
                let mut m = base.clone();
                let range = &mut m.legs[k].phi_range;
                let here = range[0] + (from.phi[k] - range[0]).rem_euclid(std::f64::consts::TAU);
                let end = rbrps::kinematics::wrap_angle(to.phi[k] - from.phi[k]);
                if over >= under {
                    range[1] = here + end.max(0.0) + 0.5 * over;
                } else {
                    range[0] = here + end.min(0.0) - 0.5 * under;
                }
                let before = candidate(&m, c.order, &a, &b, &options(ViaSearch::Local));
                assert_eq!(
                    before.status(),
                    Status::JointLimits,
                    "the first via pose's path leaves the range"
                );
                let found = candidate(&m, c.order, &a, &b, &ManeuverOptions::default());
                eprintln!(
                    "phi case: leg{} over {over:.4} under {under:.4}: {:?} {:?}",
                    k + 1,
                    found.status(),
                    found.search
                );
                assert_eq!(found.status(), Status::Valid, "a family point's path stays in the range");
                assert!(found.search.paths >= 2, "the first via pose's path was tried first");
                replay::candidate(&m, &found, &a, &b);
                return;
            }
        }
    }
    panic!("no constructed case");
}

#[test]
fn the_default_finds_a_maneuver_wherever_the_family_search_does_and_every_one_replays() {
    let m = RobotModel::builtin();
    let mut rng = StdRng::seed_from_u64(23);
    let (mut family_pairs, mut missed, mut replayed) = (0, 0, 0);
    for _ in 0..40 {
        let (a, b) = (Configuration::at(&m, &sample(&mut rng)), Configuration::at(&m, &sample(&mut rng)));
        let default = best_via_pose(&m, &a, &b, &ManeuverOptions::default());
        let family = best_via_pose(&m, &a, &b, &options(ViaSearch::Family));
        if family.best.is_some() {
            family_pairs += 1;
            missed += usize::from(default.best.is_none());
        }
        for c in default.candidates.iter().filter(|c| c.status() == Status::Valid) {
            replay::candidate(&m, c, &a, &b);
            replayed += 1;
        }
    }
    eprintln!(
        "the default misses {missed} of the {family_pairs} pairs that --family connects; {replayed} replayed"
    );
    assert!(family_pairs >= 20, "only {family_pairs} pairs connected by --family");
    assert!(20 * missed <= family_pairs, "the default misses {missed} of {family_pairs} (more than 5%)");
    assert!(replayed >= 40);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every via pose the default returns for a valid candidate, or whose path it checked, solves the four
    /// phi equations and is within every limit.
    #[test]
    fn every_via_pose_solves_the_via_equations_within_the_limits(seed in 0u64..1_000_000, k in 0usize..6) {
        let m = RobotModel::builtin();
        let mut rng = StdRng::seed_from_u64(seed);
        let (a, b) = (Configuration::at(&m, &sample(&mut rng)), Configuration::at(&m, &sample(&mut rng)));
        let order = Order::ALL[k];
        let c = candidate(&m, order, &a, &b, &ManeuverOptions::default());
        prop_assume!(c.search.paths > 0);
        let via = c.via().expect("a checked path has a via pose");
        let t = ViaTarget::new(&order, &a.phi, &b.phi);
        prop_assert!(via_residual(&m, &via.pose, &t) < 1e-9);
        prop_assert!(inverse_position(&m, &via.pose).within_limits(), "{:?}", inverse_position(&m, &via.pose).violations);
        prop_assert!(via.lengths.iter().zip(inverse_position(&m, &via.pose).lengths()).all(|(x, y)| (x - y).abs() < 1e-12));
    }
}
