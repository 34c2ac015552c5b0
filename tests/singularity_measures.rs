//! The singularity measures (paper §II-B, SPEC §2): the paper's k1, k2, n against a finite-difference
//! evaluation of system (22), the line matrix, where they vanish, and their invariance.

use nalgebra::{Matrix2, Rotation3, Vector3};
use proptest::prelude::*;
use rbrps::kinematics::{LockedPair, Pose, k_parameters, leg_states, singularity};
use rbrps::model::RobotModel;

fn builtin() -> &'static RobotModel {
    use std::sync::OnceLock;
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(RobotModel::builtin)
}

/// System (22) by finite differences, written independently of the library: move the 2RS-2US structure by
/// `θ1` (P2 follows on its circle so that |P2 − P1| stays a, eq. 1) or by `θ3` (rotation about P1P2), keep
/// the platform's position in the paper's (v3, w3) frame, and differentiate `P3·h3`, `P4·h4`.
fn fd_matrix(m: &RobotModel, pose: &Pose, pair: LockedPair, eps: f64) -> Matrix2<f64> {
    let legs = leg_states(m, pose);
    let [i, j] = pair.locked();
    let [k, l] = pair.released();
    let z = Vector3::z();
    let (a1, a2) = (m.legs[i].base_anchor, m.legs[j].base_anchor);
    let (d1, d2) = (legs[i].length, legs[j].length);
    let e = |phi: f64| Vector3::new(phi.cos(), phi.sin(), 0.0);
    let (e1, e2) = (e(legs[i].phi), e(legs[j].phi));
    let (p1, p2) = (legs[i].point, legs[j].point);
    let a = (p2 - p1).norm();
    let frame = |p1: Vector3<f64>, p2: Vector3<f64>| {
        let u3 = (p2 - p1).normalize();
        let q = (p1 - a2).normalize();
        let v3 = q.cross(&u3).normalize();
        (u3, v3, u3.cross(&v3))
    };
    // Coordinates of P3, P4 in the frame: (b, r, angle).
    let (u3, v3, w3) = frame(p1, p2);
    let coords = |p: Vector3<f64>| {
        let b = (p - p1).dot(&u3);
        let rv = p - p1 - b * u3;
        (b, rv.norm(), rv.dot(&w3).atan2(rv.dot(&v3)))
    };
    let (c3, c4) = (coords(legs[k].point), coords(legs[l].point));
    let theta = |g: Vector3<f64>, e: Vector3<f64>| g.z.atan2(g.dot(&e));
    let (t1, t2) = (theta(p1 - a1, e1), theta(p2 - a2, e2));
    // P2 on its circle at distance a from P1, the root nearest t2 (Newton in θ2).
    let p2_for = |p1: Vector3<f64>| {
        let mut t = t2;
        for _ in 0..50 {
            let p = a2 + d2 * (t.cos() * e2 + t.sin() * z);
            let dp = d2 * (-t.sin() * e2 + t.cos() * z);
            let f = (p - p1).norm_squared() - a * a;
            t -= f / (2.0 * (p - p1).dot(&dp));
        }
        a2 + d2 * (t.cos() * e2 + t.sin() * z)
    };
    let points = |dt1: f64, dt3: f64| {
        let p1 = a1 + d1 * ((t1 + dt1).cos() * e1 + (t1 + dt1).sin() * z);
        let p2 = p2_for(p1);
        let (u3, v3, w3) = frame(p1, p2);
        let place = |(b, r, ang): (f64, f64, f64)| {
            p1 + b * u3 + r * ((ang + dt3).cos() * v3 + (ang + dt3).sin() * w3)
        };
        (place(c3), place(c4))
    };
    let (h3, h4) = (legs[k].direction, legs[l].direction);
    // Central differences.
    let diff = |f: &dyn Fn(f64) -> (Vector3<f64>, Vector3<f64>)| {
        let (a3, a4) = f(eps);
        let (b3, b4) = f(-eps);
        (((a3 - b3) / (2.0 * eps)).dot(&h3), ((a4 - b4) / (2.0 * eps)).dot(&h4))
    };
    let (m11, m21) = diff(&|s| points(s, 0.0));
    let (m12, m22) = diff(&|s| points(0.0, s));
    Matrix2::new(m11, m12, m21, m22)
}

fn region_pose() -> impl Strategy<Value = [f64; 6]> {
    (-0.06..0.06f64, -0.06..0.06f64, 0.27..0.33f64, -0.15..0.15f64, -0.15..0.15f64, -0.3..0.3f64)
        .prop_map(|(x, y, z, r, p, w)| [x, y, z, r, p, w])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn k1_k2_agree_with_finite_differences(pose in region_pose(), pair in (0..6usize).prop_map(|k| LockedPair::ALL[k])) {
        let m = builtin();
        let p = Pose::from_array(pose);
        let s = singularity(m, &p, pair);
        let paper = s.paper.expect("defined in the workspace");
        let analytic = paper.m;
        // Near a fold of the RSSR loop (eq. 21's denominator near zero) θ2(θ1) turns sharply and finite
        // differences themselves do not converge: compare only where two step sizes agree.
        let fd = fd_matrix(m, &p, pair, 1e-6);
        let coarse = fd_matrix(m, &p, pair, 1e-5);
        prop_assume!((fd - coarse).norm() < 1e-7 * fd.norm());
        let scale = analytic.norm();
        prop_assert!((analytic - fd).norm() < 1e-6 * scale, "analytic {analytic} fd {fd}");
        let (k1, k2) = k_parameters(&fd);
        prop_assert!((paper.k1 - k1).abs() < 1e-5 * (1.0 + k1));
        prop_assert!((paper.k2 - k2).abs() < 1e-4 * k2);
    }

    #[test]
    fn measures_are_invariant_under_a_rotation_of_the_whole_robot(pose in region_pose(), gamma in -3.1..3.1f64,
                                                                 pair in (0..6usize).prop_map(|k| LockedPair::ALL[k])) {
        let m = builtin();
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), gamma);
        let mut rotated = m.clone();
        for leg in &mut rotated.legs {
            leg.base_anchor = rz * leg.base_anchor;
        }
        let p = Pose::from_array(pose);
        let q = Pose { translation: rz * p.translation, rotation: rz * p.rotation };
        let (a, b) = (singularity(m, &p, pair), singularity(&rotated, &q, pair));
        let (pa, pb) = (a.paper.unwrap(), b.paper.unwrap());
        prop_assert!((pa.k1 - pb.k1).abs() < 1e-8 * (1.0 + pa.k1));
        prop_assert!((pa.k2 - pb.k2).abs() < 1e-6 * pa.k2);
        prop_assert!((a.line_det - b.line_det).abs() < 1e-10 * (1.0 + a.line_det.abs()));
        prop_assert!((a.inv_cond - b.inv_cond).abs() < 1e-9);
    }
}

/// `sin` of the angle between the columns of m: zero exactly where eq. (23) holds (k2 = 1), and also
/// where a column vanishes (k1 = 0 or ∞) when measured as |det| / (|m1||m2|).
fn paper_sine(m: &Matrix2<f64>) -> f64 {
    m.determinant() / (m.column(0).norm() * m.column(1).norm())
}

/// Walks along straight pose paths, finds where the line determinant changes sign, and checks that the
/// paper's measure and the normalised one vanish there too; then the other way round.
#[test]
fn the_measures_vanish_together_along_paths() {
    let m = builtin();
    let home = m.home.to_array();
    let directions: [[f64; 6]; 6] = [
        [0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.3, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, -0.25, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.2],
        [0.1, -0.1, 0.0, 0.6, 0.0, 0.0],
        [-0.1, 0.0, 0.05, 0.0, 0.7, 0.4],
    ];
    let at = |dir: &[f64; 6], s: f64| Pose::from_array(std::array::from_fn(|c| home[c] + s * dir[c]));
    let mut found_line = 0;
    let mut found_paper = 0;
    for pair in LockedPair::ALL {
        for dir in &directions {
            let n = 400;
            let line = |s: f64| singularity(m, &at(dir, s), pair).line_det;
            let paper = |s: f64| singularity(m, &at(dir, s), pair).paper.map(|p| paper_sine(&p.m));
            for step in 0..n {
                let (s0, s1) = (step as f64 / n as f64, (step + 1) as f64 / n as f64);
                if line(s0).signum() != line(s1).signum() {
                    let s = bisect(&line, s0, s1);
                    let at_root = singularity(m, &at(dir, s), pair);
                    assert!(
                        at_root.inv_cond < 1e-7,
                        "pair {pair}: inv_cond {} at a line-det root",
                        at_root.inv_cond
                    );
                    if let Some(mm) = at_root.paper.map(|p| p.m) {
                        assert!(
                            paper_sine(&mm).abs() < 1e-5,
                            "pair {pair} s {s}: paper measure {mm} does not vanish"
                        );
                        found_line += 1;
                    }
                }
                if let (Some(a), Some(b)) = (paper(s0), paper(s1))
                    && a.signum() != b.signum()
                    && a.abs() < 0.2
                    && b.abs() < 0.2
                {
                    let s = bisect(&|s| paper(s).unwrap_or(f64::NAN), s0, s1);
                    let at_root = singularity(m, &at(dir, s), pair);
                    if paper_sine(&at_root.paper.unwrap().m).abs() < 1e-9 {
                        assert!(
                            at_root.inv_cond < 1e-6,
                            "pair {pair}: inv_cond {} at a paper root",
                            at_root.inv_cond
                        );
                        found_paper += 1;
                    }
                }
            }
        }
    }
    assert!(found_line >= 6 && found_paper >= 6, "found {found_line} line roots, {found_paper} paper roots");
}

fn bisect(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa = f(a).signum();
    for _ in 0..80 {
        let mid = 0.5 * (a + b);
        if f(mid).signum() == fa {
            a = mid;
        } else {
            b = mid;
        }
    }
    0.5 * (a + b)
}

#[test]
fn rssr_singularity_is_reported_not_crashed_on() {
    // Lean leg 2 so that its direction h2 lies in the plane of u3 and u2: search along yaw for the zero of
    // u3·(u2 × h2) and check the program reports the paper's measure as undefined there.
    let m = builtin();
    let pair = LockedPair::ALL[0];
    let g = |s: f64| {
        let p = Pose::from_array([0.0, 0.0, 0.3, 0.0, 0.0, s]);
        let legs = leg_states(m, &p);
        let (p1, p2) = (legs[0].point, legs[1].point);
        let u3 = (p2 - p1).normalize();
        u3.dot(&legs[1].swing_axis.cross(&legs[1].direction))
    };
    let mut s0 = 0.0;
    let mut found = None;
    for k in 1..=600 {
        let s1 = k as f64 * 0.01;
        if g(s0).signum() != g(s1).signum() {
            found = Some(bisect(&g, s0, s1));
            break;
        }
        s0 = s1;
    }
    let s = found.expect("an RSSR singularity exists along the yaw sweep");
    let r = singularity(m, &Pose::from_array([0.0, 0.0, 0.3, 0.0, 0.0, s]), pair);
    assert!(r.rssr_singular && r.paper.is_none(), "{r:?}");
    assert!(r.line_det.is_finite() && r.inv_cond.is_finite());
}
