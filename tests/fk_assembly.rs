//! Forward kinematics: the local tracker and every assembly mode (paper §II-A).

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use rbrps::kinematics::{
    AssemblyMode, Closure, DEFAULT_SAMPLES, LockedPair, MAX_MODES, NewtonOptions, Pose, assembly_modes,
    assembly_modes_reference, assembly_modes_with, closure_at, inverse_position,
};
use rbrps::model::RobotModel;

fn builtin() -> &'static RobotModel {
    use std::sync::OnceLock;
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(RobotModel::builtin)
}

/// Checks the properties every all-modes answer must have, and returns the number of modes.
fn check_modes(model: &RobotModel, pose: &Pose, pair: LockedPair) -> Result<usize, TestCaseError> {
    let closure = closure_at(model, pose, pair);
    let modes = assembly_modes(model, &closure);
    let length = model.characteristic_length();
    prop_assert!(modes.len() <= MAX_MODES, "{} modes", modes.len());
    for (a, m) in modes.iter().enumerate() {
        prop_assert!(closure.residual(model, &m.pose).amax() < 1e-9, "mode {a} does not close");
        for b in &modes[..a] {
            prop_assert!(b.pose.distance(&m.pose, length) > 1e-7, "mode reported twice");
        }
    }
    let nearest = modes.iter().map(|m| m.pose.distance(pose, length)).fold(f64::INFINITY, f64::min);
    prop_assert!(
        nearest < 1e-7,
        "the true pose is not among the {} modes (nearest {nearest:e})",
        modes.len()
    );
    Ok(modes.len())
}

fn region_pose() -> impl Strategy<Value = [f64; 6]> {
    (-0.04..0.04f64, -0.04..0.04f64, 0.295..0.305f64, -0.05..0.05f64, -0.05..0.05f64, -0.05..0.05f64)
        .prop_map(|(x, y, z, r, p, w)| [x, y, z, r, p, w])
}

fn far_pose() -> impl Strategy<Value = [f64; 6]> {
    (-0.15..0.15f64, -0.15..0.15f64, -0.4..0.4f64, -0.8..0.8f64, -0.8..0.8f64, -1.5..1.5f64)
        .prop_map(|(x, y, z, r, p, w)| [x, y, z, r, p, w])
}

/// `default` proptest cases, or `PROPTEST_CASES` where it is set (a long stress run raises it).
fn cases(default: u32) -> ProptestConfig {
    ProptestConfig::with_cases(
        std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default),
    )
}

fn any_pair() -> impl Strategy<Value = LockedPair> {
    (0..6usize).prop_map(|k| LockedPair::ALL[k])
}

proptest! {
    #![proptest_config(cases(400))]

    #[test]
    fn true_pose_is_among_the_modes_in_the_workspace(pose in region_pose(), pair in any_pair()) {
        check_modes(builtin(), &Pose::from_array(pose), pair)?;
    }
}

proptest! {
    #![proptest_config(cases(400))]

    #[test]
    fn true_pose_is_among_the_modes_far_beyond(pose in far_pose(), pair in any_pair()) {
        let p = Pose::from_array(pose);
        // Poses whose legs are degenerate (tip straight above its anchor) have no leg plane.
        prop_assume!(inverse_position(builtin(), &p).legs.iter().zip(&builtin().legs)
            .all(|(s, l)| (s.point - l.base_anchor).xy().norm() > 1e-3));
        // Next to a singularity two modes nearly coincide (a double root is a singular configuration);
        // there the sweep may merge a close pair (documented in the README).
        prop_assume!(rbrps::kinematics::singularity(builtin(), &p, pair).inv_cond > 1e-3);
        check_modes(builtin(), &p, pair)?;
    }

    /// Every mode, not only the true pose: the default sweep finds what one with 8 times the samples per loop
    /// finds, and one with a quarter of them finds nothing the default misses. (A quarter usually finds all of
    /// them too, but not always: see `a_quarter_of_the_samples_is_below_the_margin_at_one_far_pose`.)
    #[test]
    fn far_modes_agree_with_finer_and_coarser_sweeps(pose in far_pose(), pair in any_pair()) {
        let m = builtin();
        let p = Pose::from_array(pose);
        prop_assume!(rbrps::kinematics::singularity(m, &p, pair).inv_cond > 1e-3);
        let closure = closure_at(m, &p, pair);
        let modes = assembly_modes(m, &closure);
        let length = m.characteristic_length();
        for (what, samples) in [("finer", 8 * DEFAULT_SAMPLES), ("coarser", DEFAULT_SAMPLES / 4)] {
            let other = assembly_modes_with(m, &closure, samples);
            for o in &other {
                prop_assert!(modes.iter().any(|x| x.pose.distance(&o.pose, length) < 1e-7),
                    "the {what} sweep found a mode the default missed: {:?}", o.pose.to_array());
            }
            if what == "finer" {
                prop_assert_eq!(modes.len(), other.len(), "{} sweep", what);
            }
        }
    }
}

proptest! {
    #![proptest_config(cases(400))]

    #[test]
    fn local_fk_recovers_the_pose_from_a_close_seed(pose in region_pose(), pair in any_pair(),
                                                    dx in -0.003..0.003f64, dr in -0.01..0.01f64) {
        let m = builtin();
        let p = Pose::from_array(pose);
        let closure = closure_at(m, &p, pair);
        let seed = p.perturbed(&Vector3::new(dx, -dx, 0.5 * dx), &Vector3::new(dr, 0.5 * dr, -dr));
        let sol = closure.solve_near(m, &seed, &NewtonOptions::default()).expect("converges");
        prop_assert!(sol.pose.distance(&p, m.characteristic_length()) < 1e-9);
        prop_assert!(sol.iterations <= 8);
    }
}

#[test]
fn unreachable_lengths_fail_as_a_value() {
    let m = builtin();
    let closure = Closure { pair: LockedPair::ALL[0], phi: [-2.66, -2.14], lengths: [0.05, 2.0, 0.05, 2.0] };
    let r = closure.solve_near(m, &m.home, &NewtonOptions::default());
    assert!(r.is_err(), "{r:?}");
    assert!(assembly_modes(m, &closure).is_empty());
}

/// A robot with random anchors (off the base and platform planes too, so no mirror symmetry helps).
fn random_geometry(rng: &mut StdRng) -> RobotModel {
    let mut m = RobotModel::builtin();
    for leg in &mut m.legs {
        let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let b: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let (ra, rb): (f64, f64) = (rng.random_range(0.12..0.25), rng.random_range(0.05..0.13));
        leg.base_anchor = Vector3::new(ra * a.cos(), ra * a.sin(), rng.random_range(-0.03..0.03));
        leg.platform_anchor = Vector3::new(rb * b.cos(), rb * b.sin(), rng.random_range(-0.02..0.02));
    }
    m
}

fn random_rotation(rng: &mut StdRng) -> Rotation3<f64> {
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    ));
    q.to_rotation_matrix()
}

/// Brute force: Newton from many random poses, every distinct converged pose.
fn multistart(model: &RobotModel, closure: &Closure, seeds: usize, rng: &mut StdRng) -> Vec<Pose> {
    let opts = NewtonOptions { tolerance: 1e-12, max_iterations: 60, max_step: 0.05 };
    let mut found: Vec<Pose> = Vec::new();
    for _ in 0..seeds {
        let seed = Pose {
            translation: Vector3::new(
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.5..0.5),
            ),
            rotation: random_rotation(rng),
        };
        if let Ok(s) = closure.solve_near(model, &seed, &opts)
            && found.iter().all(|f| f.distance(&s.pose, 0.1) > 1e-7)
        {
            found.push(s.pose);
        }
    }
    found
}

#[test]
fn all_modes_agree_with_multistart_newton_on_random_geometries() {
    let mut rng = StdRng::seed_from_u64(7);
    let mut total = 0;
    for case in 0..6 {
        let m = random_geometry(&mut rng);
        let pose = Pose {
            translation: Vector3::new(rng.random_range(-0.03..0.03), rng.random_range(-0.03..0.03), 0.3),
            rotation: Rotation3::from_euler_angles(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.5..0.5),
            ),
        };
        let pair = LockedPair::ALL[case % 6];
        let closure = closure_at(&m, &pose, pair);
        let modes = assembly_modes(&m, &closure);
        let brute = multistart(&m, &closure, 4000, &mut rng);
        for b in &brute {
            assert!(
                modes.iter().any(|x| x.pose.distance(b, 0.1) < 1e-6),
                "case {case}: multistart found a mode the sweep missed: {:?}",
                b.to_array()
            );
        }
        assert_eq!(
            modes.len(),
            brute.len(),
            "case {case}: sweep {} vs multistart {}",
            modes.len(),
            brute.len()
        );
        total += modes.len();
    }
    assert!(total >= 12, "the random geometries should have several modes each ({total})");
}

/// The showcase (README): a geometry and a pose whose lengths admit 16 real assembly modes with legs 1,2
/// locked, found by `cargo run --release --example assembly_showcase` (random search + hill climbing).
#[test]
fn showcase_has_its_modes() {
    let anchors = [
        ([0.075433, 0.016314, -0.021808], [-0.033185, 0.125465, -0.094331]),
        ([-0.035080, 0.073092, -0.042332], [0.020767, -0.061607, -0.073698]),
        ([0.103251, -0.135965, 0.027857], [-0.168220, 0.100345, -0.003307]),
        ([0.128234, -0.019135, -0.078795], [0.056419, 0.015526, 0.072540]),
    ];
    let mut m = RobotModel::builtin();
    for (leg, (a, b)) in m.legs.iter_mut().zip(anchors) {
        leg.base_anchor = Vector3::from(a);
        leg.platform_anchor = Vector3::from(b);
    }
    let pose = Pose::from_array([
        0.05127182925041106,
        -0.029009172812473588,
        0.0471639555988671,
        -0.19682972148313052,
        0.2822175495920673,
        0.38199768752418034,
    ]);
    let closure = closure_at(&m, &pose, LockedPair::ALL[0]);
    let modes = assembly_modes(&m, &closure);
    assert_eq!(modes.len(), 16);
    // The brute force agrees.
    let brute = multistart(&m, &closure, 6000, &mut StdRng::seed_from_u64(3));
    assert!(brute.len() <= 16 && brute.iter().all(|b| modes.iter().any(|x| x.pose.distance(b, 0.1) < 1e-6)));
}

/// A far pose (found by the property test above in a CI run) where a sweep with a quarter of the default
/// samples per loop finds 4 of the 8 modes: the default finds what 8 times the samples find. The quarter is a
/// margin the default keeps on most far poses, not on all.
#[test]
fn a_quarter_of_the_samples_is_below_the_margin_at_one_far_pose() {
    let m = builtin();
    let pose = Pose::from_array([
        -0.1442246234843433,
        -0.034784971146110705,
        -0.06420396392448573,
        0.21304552485391928,
        0.453584305280186,
        1.3930245787320377,
    ]);
    let closure = closure_at(m, &pose, LockedPair::ALL[0]);
    let length = m.characteristic_length();
    let modes = assembly_modes(m, &closure);
    let fine = assembly_modes_with(m, &closure, 8 * DEFAULT_SAMPLES);
    assert_eq!(modes.len(), 8);
    assert_eq!(fine.len(), 8);
    assert!(fine.iter().all(|f| modes.iter().any(|x| x.pose.distance(&f.pose, length) < 1e-7)));
    assert!(modes.iter().any(|x| x.pose.distance(&pose, length) < 1e-7), "the true pose is missing");
    let coarse = assembly_modes_with(m, &closure, DEFAULT_SAMPLES / 4);
    assert!(
        coarse.len() < 8
            && coarse.iter().all(|c| modes.iter().any(|x| x.pose.distance(&c.pose, length) < 1e-7))
    );
}

/// Far poses where earlier versions of the sweep lost modes: a P3 branch piece shorter than a cell next to an
/// RSSR branch end, three roots in one cell next to a near-pinch of the RSSR loop, a near-pinch of a P3 loop
/// between a minimum and a maximum of its discriminant, a close pair inside one cell. Even with an eighth of
/// the samples the sweep finds what one with 8 times the default finds.
#[test]
fn hard_far_cases_keep_their_modes() {
    let cases = [
        (
            3,
            [
                0.0636768465104099,
                -0.0320896982896034,
                0.3188950465315633,
                -0.3056119754030306,
                0.275238531206655,
                -0.0216733381166518,
            ],
        ),
        (
            4,
            [
                -0.0272782346646516,
                -0.1271753150603146,
                -0.0413314108816493,
                0.3556589519741074,
                0.5798530350949758,
                -1.0586780789257448,
            ],
        ),
        (
            0,
            [
                -0.1478794718215665,
                -0.0509324722504048,
                0.1338943088539677,
                0.2037852938013447,
                0.2989047761427828,
                -0.7203029306866953,
            ],
        ),
        (
            2,
            [
                -0.0193794022038664,
                -0.1209335602358808,
                -0.2353689590498274,
                0.2434126745374698,
                -0.6536729980738226,
                1.259670475819127,
            ],
        ),
    ];
    let m = builtin();
    let length = m.characteristic_length();
    for (pair, pose) in cases {
        let p = Pose::from_array(pose);
        let closure = closure_at(m, &p, LockedPair::ALL[pair]);
        let fine = assembly_modes_with(m, &closure, 8 * DEFAULT_SAMPLES);
        assert!(
            fine.iter().any(|f| f.pose.distance(&p, length) < 1e-7),
            "pair {pair}: the true pose is missing"
        );
        for samples in [DEFAULT_SAMPLES, DEFAULT_SAMPLES / 8] {
            let modes = assembly_modes_with(m, &closure, samples);
            assert_eq!(modes.len(), fine.len(), "pair {pair}, {samples} samples per loop");
            for f in &fine {
                assert!(
                    modes.iter().any(|x| x.pose.distance(&f.pose, length) < 1e-7),
                    "pair {pair}, {samples} samples per loop: missed {:?}",
                    f.pose.to_array()
                );
            }
        }
    }
}

/// A far pose where the resultant sweep with 24 first samples per loop lost four modes (two mirrored pairs of
/// roots of `F` 0.076 apart, the dip between them inside one first cell and invisible at its ends; found by
/// `examples/fk_stress.rs -- 2000 7 far-singular 8`): the default finds what the reference sweep at 8 times
/// the samples finds.
#[test]
fn a_close_pair_of_resultant_roots_inside_a_first_cell_is_found() {
    let m = builtin();
    let pose = Pose::from_array([
        0.10599845137513822,
        -0.041784344062044135,
        -0.22184784013953465,
        0.4357556693310726,
        -0.2443465769947072,
        -0.06331153583064042,
    ]);
    let closure = closure_at(m, &pose, LockedPair::ALL[4]);
    let reference = assembly_modes_reference(m, &closure, 8 * DEFAULT_SAMPLES);
    let modes = assembly_modes(m, &closure);
    assert_eq!(reference.len(), 8, "the reference's modes");
    assert_eq!(modes.len(), reference.len());
    let length = m.characteristic_length();
    for r in &reference {
        assert!(
            modes.iter().any(|x| x.pose.distance(&r.pose, length) < 1e-9),
            "missed {:?}",
            r.pose.to_array()
        );
    }
}

/// A random pose near the workspace of a random geometry: up to 5 cm off centre, 0.4 rad tilted.
fn random_pose(rng: &mut StdRng) -> [f64; 6] {
    let mut p = [0.0; 6];
    for (k, v) in p.iter_mut().enumerate() {
        let half = if k < 3 { 0.05 } else { 0.4 };
        *v = rng.random_range(-half..half);
    }
    p[2] += 0.3;
    p
}

/// A pose within `delta` (pose units, metres and radians) of a singular one of `pair`: along segments from
/// `a` to random poses up to 0.08 m / 0.6 rad away (up to eight), the first where the line matrix's
/// determinant changes sign between two of 32 points; the crossing is bisected and the pose put `delta` to
/// either side of it.
fn near_singular(
    m: &RobotModel,
    a: [f64; 6],
    pair: LockedPair,
    delta: f64,
    rng: &mut StdRng,
) -> Option<[f64; 6]> {
    (0..8).find_map(|_| {
        let mut b = a;
        for (k, v) in b.iter_mut().enumerate() {
            let half = if k < 3 { 0.08 } else { 0.6 };
            *v += rng.random_range(-half..half);
        }
        let at = |s: f64| -> [f64; 6] { std::array::from_fn(|k| a[k] + s * (b[k] - a[k])) };
        let det = |s: f64| rbrps::kinematics::singularity(m, &Pose::from_array(at(s)), pair).line_det;
        let (mut lo, mut hi) = (0..32)
            .map(|k| (k as f64 / 32.0, (k + 1) as f64 / 32.0))
            .find(|&(l, h)| det(l) * det(h) < 0.0)?;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if det(mid) * det(lo) < 0.0 { hi = mid } else { lo = mid }
        }
        let length = b.iter().zip(&a).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt();
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        Some(at(lo + side * delta / length))
    })
}

proptest! {
    #![proptest_config(cases(300))]

    /// The resultant sweep finds exactly the modes of the reference sweep (the method before it) at 8 times
    /// the samples, on random geometries (anchors off the base and platform planes), at random poses and, in
    /// half the cases, at poses 1e-4 to 1e-2 from a singular one (`near_singular`: two modes there are 1e-4
    /// to 1e-2 apart, as a double root comes apart): the same number of modes, each within 1e-9 of one of the
    /// other set.
    #[test]
    fn modes_agree_with_the_reference_sweep_on_random_geometries(
        seed in any::<u64>(), pair in any_pair(), near in any::<bool>(), log_delta in -4.0..-2.0f64,
    ) {
        let mut rng = StdRng::seed_from_u64(seed);
        let m = random_geometry(&mut rng);
        let mut pose = random_pose(&mut rng);
        if near {
            pose = near_singular(&m, pose, pair, 10f64.powf(log_delta), &mut rng).unwrap_or(pose);
        }
        let p = Pose::from_array(pose);
        prop_assume!(inverse_position(&m, &p).legs.iter().zip(&m.legs)
            .all(|(s, l)| (s.point - l.base_anchor).xy().norm() > 1e-3));
        let closure = closure_at(&m, &p, pair);
        let modes = assembly_modes(&m, &closure);
        let reference = assembly_modes_reference(&m, &closure, 8 * DEFAULT_SAMPLES);
        let length = m.characteristic_length();
        let within = |a: &[AssemblyMode], b: &AssemblyMode| {
            a.iter().map(|x| x.pose.distance(&b.pose, length)).fold(f64::INFINITY, f64::min) < 1e-9
        };
        for r in &reference {
            prop_assert!(within(&modes, r), "missed {:?} (pose {pose:?}, pair {pair})", r.pose.to_array());
        }
        for x in &modes {
            prop_assert!(within(&reference, x), "extra {:?} (pose {pose:?}, pair {pair})", x.pose.to_array());
        }
        prop_assert_eq!(modes.len(), reference.len());
    }
}
