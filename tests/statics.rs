//! The statics (SPEC §2 "Statics") against an independent formulation: the four leg-point forces as 12
//! unknowns, with each leg's joint conditions written out from its URDF chain (the lock axis z, the swing
//! axis of the yoke, the slide axis), the platform's equilibrium with moments about an arbitrary point, and
//! a dense solve. The line matrix is not used. Then the properties: the equilibrium residual, independence
//! of the moment point, mirror symmetry, and forces that grow without bound towards a singularity.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use proptest::prelude::*;
use rbrps::kinematics::{
    Forces, GRAVITY, Load, LockedPair, Pose, Statics, leg_states, line_matrix, statics, statics_signed,
};
use rbrps::model::{Inertial, LEGS, RobotModel};

fn builtin() -> &'static RobotModel {
    use std::sync::OnceLock;
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(RobotModel::builtin)
}

/// The built-in robot with masses on the legs' cylinders and rods, off their axes.
fn heavy_legs() -> &'static RobotModel {
    use std::sync::OnceLock;
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(|| {
        let mut m = RobotModel::builtin();
        for (k, leg) in m.legs.iter_mut().enumerate() {
            let s = k as f64;
            leg.masses.cylinder =
                Inertial { mass: 0.05 + 0.01 * s, com: Vector3::new(0.12, 0.004 * s, -0.006) };
            leg.masses.rod = Inertial { mass: 0.02 + 0.005 * s, com: Vector3::new(-0.04, -0.003, 0.002 * s) };
        }
        m
    })
}

/// One leg at a pose, from its URDF chain: `R = Rz(phi)·Ry(−theta)` takes the cylinder's and rod's frames
/// (x along the slide) to the world; the swing axis is the yoke's `0 −1 0`.
struct Chain {
    a: Vector3<f64>,
    p: Vector3<f64>,
    r: Rotation3<f64>,
    swing: Vector3<f64>,
    /// Moment about `a` of the leg links' weights.
    weight_moment: Vector3<f64>,
    rod_weight: Vector3<f64>,
}

fn chain(m: &RobotModel, pose: &Pose, k: usize, gravity: bool) -> Chain {
    let leg = &m.legs[k];
    let p = pose.translation + pose.rotation * leg.platform_anchor;
    let g = p - leg.base_anchor;
    let phi = g.y.atan2(g.x);
    let theta = g.z.atan2(g.xy().norm());
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), phi)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), -theta);
    let yoke = Rotation3::from_axis_angle(&Vector3::z_axis(), phi);
    let down = Vector3::new(0.0, 0.0, if gravity { -GRAVITY } else { 0.0 });
    let (cyl, rod) = (&leg.masses.cylinder, &leg.masses.rod);
    let c_cyl = leg.base_anchor + r * cyl.com;
    let c_rod = p + r * rod.com;
    let weight_moment = (c_cyl - leg.base_anchor).cross(&(cyl.mass * down))
        + (c_rod - leg.base_anchor).cross(&(rod.mass * down));
    Chain {
        a: leg.base_anchor,
        p,
        r,
        swing: yoke * -Vector3::y(),
        weight_moment,
        rod_weight: rod.mass * down,
    }
}

/// The applied force and its moment about `q` (everything but the legs).
fn applied(m: &RobotModel, pose: &Pose, load: &Load, q: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let down = Vector3::new(0.0, 0.0, -GRAVITY);
    let t = pose.translation;
    let wf = Vector3::new(load.wrench[0], load.wrench[1], load.wrench[2]);
    let wm = Vector3::new(load.wrench[3], load.wrench[4], load.wrench[5]);
    let (mut f, mut mq) = (wf, wm + (t - q).cross(&wf));
    let mut weigh = |mass: f64, at: Vector3<f64>| {
        f += mass * down;
        mq += (at - q).cross(&(mass * down));
    };
    weigh(load.mass, pose.transform(&Vector3::from(load.at)));
    if load.gravity {
        weigh(m.platform_mass.mass, pose.transform(&m.platform_mass.com));
    }
    (f, mq)
}

/// 12 unknowns (f_1..f_4, the forces of the legs on the platform), 12 equations, moments about `q`. Returns
/// the actuator forces, the locked brakes' torques and the leg forces.
fn independent(
    m: &RobotModel,
    pose: &Pose,
    pair: LockedPair,
    load: &Load,
    q: &Vector3<f64>,
) -> ([f64; 4], [f64; 2], [Vector3<f64>; 4]) {
    let legs: Vec<Chain> = (0..LEGS).map(|k| chain(m, pose, k, load.gravity)).collect();
    let (mut a, mut b) = (DMatrix::<f64>::zeros(12, 12), DVector::<f64>::zeros(12));
    let (f, mq) = applied(m, pose, load, q);
    let cross = |v: &Vector3<f64>| v.cross_matrix();
    for (k, l) in legs.iter().enumerate() {
        for r in 0..3 {
            a[(r, 3 * k + r)] = 1.0;
        }
        // (P − q) × f as a matrix times f.
        a.view_mut((3, 3 * k), (3, 3)).copy_from(&cross(&(l.p - q)));
    }
    b.rows_mut(0, 3).copy_from(&-f);
    b.rows_mut(3, 3).copy_from(&-mq);
    // The joints: the leg's reaction moment at A, g × f − (weights' moment), has no component about a
    // free axis.
    let mut row = 6;
    for (k, l) in legs.iter().enumerate() {
        let g = l.p - l.a;
        let mut free = vec![l.swing];
        if !pair.is_locked(k) {
            free.push(Vector3::z());
        }
        for axis in free {
            // (g × f)·axis = f·(axis × g)
            let c = axis.cross(&g);
            for r in 0..3 {
                a[(row, 3 * k + r)] = c[r];
            }
            b[row] = l.weight_moment.dot(&axis);
            row += 1;
        }
    }
    assert_eq!(row, 12);
    let x = a.full_piv_lu().solve(&b).expect("not singular");
    let fk: [Vector3<f64>; 4] = std::array::from_fn(|k| Vector3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2]));
    // The rod along the slide axis: the actuator pushes it out with a, the platform pushes back with f.
    let actuator = std::array::from_fn(|k| (fk[k] - legs[k].rod_weight).dot(&(legs[k].r * Vector3::x())));
    let brake = pair.locked().map(|k| {
        let g = legs[k].p - legs[k].a;
        (g.cross(&fk[k]) - legs[k].weight_moment).dot(&Vector3::z())
    });
    (actuator, brake, fk)
}

fn held(s: Statics) -> Forces {
    *s.forces().expect("not singular")
}

fn close(a: &[f64], b: &[f64], rel: f64) -> bool {
    let scale = a.iter().chain(b).fold(1.0f64, |s, v| s.max(v.abs()));
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= rel * scale)
}

prop_compose! {
    fn a_pose()(v in prop::array::uniform6(-1.0f64..1.0)) -> Pose {
        Pose::from_array([
            0.05 * v[0], 0.05 * v[1], 0.30 + 0.01 * v[2], 0.08 * v[3], 0.08 * v[4], 0.08 * v[5],
        ])
    }
}

prop_compose! {
    fn a_load()(mass in 0.0f64..5.0, at in prop::array::uniform3(-0.1f64..0.1),
                w in prop::array::uniform6(-3.0f64..3.0), gravity in any::<bool>()) -> Load {
        Load { mass, at, wrench: [w[0], w[1], w[2], 0.1 * w[3], 0.1 * w[4], 0.1 * w[5]], gravity }
    }
}

fn well_conditioned(m: &RobotModel, pose: &Pose, pair: LockedPair) -> bool {
    let legs = leg_states(m, pose);
    line_matrix(&legs, &pose.translation, pair, m.characteristic_length()).inverse_condition() > 0.01
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// `rbrps forces` agrees with the independent statics to 1e-9 relative, moments about any point, with
    /// and without the legs' own weights.
    #[test]
    fn agrees_with_twelve_unknowns(pose in a_pose(), p in 0usize..6, load in a_load(),
                                   q in prop::array::uniform3(-1.0f64..1.0), heavy in any::<bool>()) {
        let m = if heavy { heavy_legs() } else { builtin() };
        let pair = LockedPair::ALL[p];
        prop_assume!(well_conditioned(m, &pose, pair));
        let f = held(statics(m, &pose, pair, &load));
        let (act, brake, _) = independent(m, &pose, pair, &load, &Vector3::from(q));
        prop_assert!(close(&f.actuator, &act, 1e-9), "{:?} vs {:?}", f.actuator, act);
        prop_assert!(close(&f.brake, &brake, 1e-9), "{:?} vs {:?}", f.brake, brake);
    }

    /// The determinant's sign that `statics_signed` gives ValidPath from its factorisation is the line
    /// matrix's own, wherever the path check's margin floor (0.02) lets a pose through, and the forces are
    /// those of `statics`.
    #[test]
    fn the_signed_statics_give_the_line_matrix_sign(pose in a_pose(), p in 0usize..6, load in a_load()) {
        let m = builtin();
        let pair = LockedPair::ALL[p];
        let legs = leg_states(m, &pose);
        let lm = line_matrix(&legs, &pose.translation, pair, m.characteristic_length());
        prop_assume!(lm.inverse_condition() >= 0.02);
        let (s, sign) = statics_signed(m, &pose, &legs, &lm, pair, &load);
        prop_assert_eq!(sign, lm.determinant().signum());
        prop_assert_eq!(s, statics(m, &pose, pair, &load));
    }

    /// The forces rebuilt from what the statics report (the actuator force along the slide, the brake torque
    /// about z, the joint conditions) hold the platform: the residual is below 1e-9 N and N·m.
    #[test]
    fn the_platform_is_in_equilibrium(pose in a_pose(), p in 0usize..6, load in a_load(), heavy in any::<bool>()) {
        let m = if heavy { heavy_legs() } else { builtin() };
        let pair = LockedPair::ALL[p];
        prop_assume!(well_conditioned(m, &pose, pair));
        let f = held(statics(m, &pose, pair, &load));
        let q = pose.translation;
        let (mut total, mut moment) = applied(m, &pose, &load, &q);
        let mut brake = f.brake.iter();
        for k in 0..LEGS {
            let l = chain(m, &pose, k, load.gravity);
            let g = l.p - l.a;
            let slide = l.r * Vector3::x();
            // f·slide = a + rod weight along it; f·(z × g) = brake torque (0 released); f·(swing × g) = the
            // weights' moment about the swing axis.
            let torque = if pair.is_locked(k) { *brake.next().unwrap() } else { 0.0 };
            let rows = Matrix3::from_rows(&[
                slide.transpose(),
                Vector3::z().cross(&g).transpose(),
                l.swing.cross(&g).transpose(),
            ]);
            let rhs = Vector3::new(
                f.actuator[k] + l.rod_weight.dot(&slide),
                torque + l.weight_moment.z,
                l.weight_moment.dot(&l.swing),
            );
            let fk = rows.lu().solve(&rhs).unwrap();
            total += fk;
            moment += (l.p - q).cross(&fk);
        }
        prop_assert!(total.norm() <= 1e-9 && moment.norm() <= 1e-9, "{total:?} {moment:?}");
    }

    /// The robot is mirror-symmetric about a vertical plane (legs 1↔2, 3↔4): a mirrored pose under a load at
    /// the platform centre gives the same actuator forces on the mirrored legs, and brake torques of opposite
    /// sense.
    #[test]
    fn mirrored_poses_give_mirrored_forces(pose in a_pose(), p in 0usize..6, mass in 0.0f64..3.0) {
        let (m, mirror, swap) = symmetric();
        let (mirror, swap) = (*mirror, *swap);
        let pair = LockedPair::ALL[p];
        let [i, j] = pair.locked();
        let twin = LockedPair::new(swap[i], swap[j]).unwrap();
        prop_assume!(well_conditioned(m, &pose, pair));
        let mirrored = Pose {
            translation: mirror * pose.translation,
            rotation: Rotation3::from_matrix_unchecked(mirror * pose.rotation.matrix() * mirror),
        };
        let load = Load { mass, ..Load::default() };
        let (a, b) = (held(statics(m, &pose, pair, &load)), held(statics(m, &mirrored, twin, &load)));
        let swapped: [f64; 4] = std::array::from_fn(|k| b.actuator[swap[k]]);
        prop_assert!(close(&a.actuator, &swapped, 1e-9), "{:?} vs {:?}", a.actuator, swapped);
        for (r, k) in pair.locked().into_iter().enumerate() {
            let r2 = twin.locked().iter().position(|&t| t == swap[k]).unwrap();
            prop_assert!((a.brake[r] + b.brake[r2]).abs() <= 1e-9 * (1.0 + a.brake[r].abs()));
        }
    }

    /// Towards a parallel singularity the forces grow like 1/margin: at a tenth of the distance, at least
    /// three to six times as large; at the singularity itself, `Singular` or beyond any rating.
    #[test]
    fn forces_grow_without_bound_at_a_singularity(pose in a_pose(), p in 0usize..6,
                                                  dir in prop::array::uniform3(-1.0f64..1.0)) {
        let m = builtin();
        let pair = LockedPair::ALL[p];
        let dir = Vector3::from(dir);
        prop_assume!(dir.norm() > 0.1);
        let dir = dir.normalize();
        let at = |s: f64| Pose { translation: pose.translation + s * dir, ..pose };
        let det = |s: f64| {
            let q = at(s);
            line_matrix(&leg_states(m, &q), &q.translation, pair, m.characteristic_length()).determinant()
        };
        // The nearest sign change of the line determinant within 0.15 m either way, then bisection to its
        // root; `lo` stays on the start's side.
        let step = |k: i32| if k % 2 == 0 { 1e-3 * f64::from(k / 2) } else { -1e-3 * f64::from(k / 2 + 1) };
        let root = (1..300).map(step).find(|s| det(*s).signum() != det(0.0).signum());
        prop_assume!(root.is_some());
        let hi0 = root.unwrap();
        let (mut lo, mut hi) = (hi0 - 1e-3 * hi0.signum(), hi0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if det(mid).signum() == det(lo).signum() { lo = mid } else { hi = mid }
        }
        let load = Load { wrench: [0.3, -0.2, 0.1, 0.01, 0.02, -0.01], ..Load::default() };
        let largest = |s: f64| match statics(m, &at(s), pair, &load) {
            Statics::Held(f) => f.actuator.iter().chain(&f.brake).fold(0.0f64, |a, v| a.max(v.abs())),
            Statics::Singular => f64::INFINITY,
        };
        // Close in, 1/distance dominates: ten times nearer, (nearly) ten times the force. How close "close" is
        // depends on how much of the load the singular direction carries: the regular part (~3.5–5 N) can
        // still outweigh it at 1e-8 m (cases found: 3.71, 3.51, then 27.0 N at 1e-5, 1e-6, 1e-7 m; 4.77, 4.81,
        // then 71.0 N at 1e-7, 1e-8, 1e-9 m), so the growth is checked down to 1e-12 m.
        let back = |d: f64| largest(lo - d * hi0.signum());
        let (far, near, nearer) = (back(1e-7), back(1e-11), back(1e-12));
        prop_assert!(near >= 30.0 * far && nearer >= 3.0 * near, "{far} {near} {nearer}");
        prop_assert!(largest(lo).min(largest(hi)) > 1e4, "{} {}", largest(lo), largest(hi));
    }
}

/// The built-in robot made exactly mirror-symmetric (its URDF rounds the anchors to six digits): legs 2 and 4
/// are the mirror images of legs 1 and 3.
fn symmetric() -> &'static (RobotModel, nalgebra::Matrix3<f64>, [usize; 4]) {
    use std::sync::OnceLock;
    static M: OnceLock<(RobotModel, nalgebra::Matrix3<f64>, [usize; 4])> = OnceLock::new();
    M.get_or_init(|| {
        let mut m = RobotModel::builtin();
        let (mirror, swap) = mirror_of(&m);
        for k in [0, 2] {
            let (a, b) = (mirror * m.legs[k].base_anchor, mirror * m.legs[k].platform_anchor);
            m.legs[swap[k]].base_anchor = a;
            m.legs[swap[k]].platform_anchor = b;
        }
        (m, mirror, swap)
    })
}

/// The reflection that maps the built-in robot onto itself (about the vertical plane halfway between the
/// base anchors of legs 1 and 2) and the leg it maps each leg to; checked, not assumed.
fn mirror_of(m: &RobotModel) -> (nalgebra::Matrix3<f64>, [usize; 4]) {
    let angle = |v: &Vector3<f64>| v.y.atan2(v.x);
    let half = 0.5 * (angle(&m.legs[0].base_anchor) + angle(&m.legs[1].base_anchor));
    // Across the vertical plane through the horizontal direction at `half`: flip the plane's normal.
    let n = Vector3::new(-half.sin(), half.cos(), 0.0);
    let mirror = nalgebra::Matrix3::identity() - 2.0 * n * n.transpose();
    let swap = std::array::from_fn(|k| {
        let image = mirror * m.legs[k].base_anchor;
        let other =
            (0..LEGS).find(|&o| (m.legs[o].base_anchor - image).norm() < 1e-5).expect("a mirror image");
        assert!((m.legs[other].platform_anchor - mirror * m.legs[k].platform_anchor).norm() < 1e-5);
        other
    });
    (mirror, swap)
}

#[test]
fn a_singular_pose_is_a_value_not_a_nan() {
    // All four spherical joints at the platform centre: the platform turns freely about it, for every pair.
    let mut m = RobotModel::builtin();
    for leg in m.legs.iter_mut() {
        leg.platform_anchor = Vector3::zeros();
    }
    for pair in LockedPair::ALL {
        assert_eq!(statics(&m, &m.home, pair, &Load::default()), Statics::Singular, "{pair}");
    }
    // A symmetric layout (README, "Leg layout"): singular to nine digits; whatever comes out is a number.
    let mut m = RobotModel::builtin();
    for (k, leg) in m.legs.iter_mut().enumerate() {
        let a = k as f64 * std::f64::consts::FRAC_PI_2;
        leg.base_anchor = Vector3::new(0.2 * a.cos(), 0.2 * a.sin(), 0.0);
        leg.platform_anchor = Vector3::new(0.1 * a.cos(), 0.1 * a.sin(), 0.0);
    }
    let load = Load { wrench: [0.3, -0.2, 0.1, 0.01, 0.02, -0.01], ..Load::default() };
    for pair in LockedPair::ALL {
        match statics(&m, &m.home, pair, &load) {
            Statics::Singular => {}
            Statics::Held(f) => assert!(f.actuator.iter().chain(&f.brake).all(|v| v.is_finite()), "{f:?}"),
        }
    }
}
