//! The paper's first elimination (§II-A, after eq. 9): `c3`, `s3` eliminated from eqs. (2) and (3), which
//! leaves one equation `F = 0` in the position of `P1` and of the `P1P2` axis alone — a polynomial in their
//! coordinates, with no square root and no frame about the axis.
//!
//! With `ρ` the unit radius direction of `P3` about the axis and `c_k = P1 + b_k·u − A_k`, eq. (2) reads
//! `x·ρ = g3` and eq. (3), through eqs. (8)–(9), `y·ρ = g4`, where `x` is `c3` without its component along
//! `u`, `y` is `c4`'s turned back by `φ34` about `u`, and `g_k = (d_k² − |c_k|² − r_k²)/(2 r_k)`. Two lines
//! of the plane normal to `u` meet the unit circle at a common point exactly when
//! `F = |g3·y − g4·x|² − (x × y)² = 0` (the intersection of the lines, `ρ`, has `|ρ|² − 1 = F/(x × y)²`).
//! `F` is also `|x|²` times the product of eq. (3)'s residuals `y·ρ − g4` at the two `ρ` of eq. (2) (complex
//! where eq. (2) has none, and `F > 0` there), so it is smooth through the branch ends of eq. (2), and its
//! roots along the level-1 loops are the assembly modes, each once — two modes that share `P1` and `P2`
//! make a double root. Every product is written with the scalars `c3·u`, `c4·u`, `|c3|²`, `|c4|²`, `c3·c4`
//! and `(c3 × c4)·u`.

use super::point::{Axis, Point};
use nalgebra::Vector3;

/// The platform data of eqs. (2), (3) and (6)–(9) about the `P1P2` axis.
#[derive(Debug, Clone, Copy)]
pub(super) struct Resultant {
    /// `A3`, `A4`.
    a3: Vector3<f64>,
    a4: Vector3<f64>,
    /// `d3`, `d4`.
    d3: f64,
    d4: f64,
    /// Along-axis offsets and radii of `P3`, `P4` (paper Fig. 2).
    b3: f64,
    b4: f64,
    r3: f64,
    r4: f64,
    /// `cos φ34`, `sin φ34`.
    cos34: f64,
    sin34: f64,
    /// `A3 − A4`, `A3 × A4`, `d_k² − r_k² − b_k²` and `1/(2 r_k)`, for [`Resultant::at`].
    a34: Vector3<f64>,
    a3xa4: Vector3<f64>,
    k3: f64,
    k4: f64,
    inv_2r3: f64,
    inv_2r4: f64,
}

impl Resultant {
    /// The resultant of eqs. (2) and (3) for `A3`, `A4`, `d3`, `d4` and the platform's `b3`, `b4`, `r3`, `r4`,
    /// `φ34` (paper Fig. 2).
    pub fn new(a: [Vector3<f64>; 2], d: [f64; 2], b: [f64; 2], r: [f64; 2], phi34: (f64, f64)) -> Self {
        let ([a3, a4], [d3, d4], [b3, b4], [r3, r4]) = (a, d, b, r);
        Self {
            a3,
            a4,
            d3,
            d4,
            b3,
            b4,
            r3,
            r4,
            cos34: phi34.0,
            sin34: phi34.1,
            a34: a3 - a4,
            a3xa4: a3.cross(&a4),
            k3: d3 * d3 - r3 * r3 - b3 * b3,
            k4: d4 * d4 - r4 * r4 - b4 * b4,
            inv_2r3: 0.5 / r3,
            inv_2r4: 0.5 / r4,
        }
    }

    /// `F` and its derivative w.r.t. the loop parameter at `ax`.
    ///
    /// With `w_k = P1 − A_k` the along-axis offsets cancel from the products: `|x|² = |w3|² − (w3·u)²`,
    /// `|y|² = |w4|² − (w4·u)²`, `x⊥·y⊥ = w3·w4 − (w3·u)(w4·u)`, and `(w3 × w4)·u` with
    /// `w3 × w4 = P1 × (A3 − A4) + A3 × A4`, linear in `P1`.
    #[inline]
    pub fn at(&self, ax: &Axis) -> (f64, f64) {
        let (p1, p1_d, u, u_d) = (ax.p1, ax.p1_d, ax.u, ax.u_d);
        let (w3, w4) = (p1 - self.a3, p1 - self.a4);
        let (s3, s4) = (w3.dot(&u), w4.dot(&u));
        let s3_d = p1_d.dot(&u) + w3.dot(&u_d);
        let s4_d = s3_d + self.a34.dot(&u_d);
        let (n3, n4, m) = (w3.norm_squared(), w4.norm_squared(), w3.dot(&w4));
        let (n3_d, n4_d) = (2.0 * w3.dot(&p1_d), 2.0 * w4.dot(&p1_d));
        let m_d = 0.5 * (n3_d + n4_d);
        let q = p1.cross(&self.a34) + self.a3xa4;
        let t = q.dot(&u);
        let t_d = p1_d.cross(&self.a34).dot(&u) + q.dot(&u_d);
        let (xx, yy, p) = (n3 - s3 * s3, n4 - s4 * s4, m - s3 * s4);
        let (xx_d, yy_d) = (n3_d - 2.0 * s3 * s3_d, n4_d - 2.0 * s4 * s4_d);
        let p_d = m_d - s3_d * s4 - s3 * s4_d;
        let (c, s) = (self.cos34, self.sin34);
        let (xy, xy_d) = (c * p + s * t, c * p_d + s * t_d);
        let (xc, xc_d) = (c * t - s * p, c * t_d - s * p_d);
        // g_k = (d_k² − r_k² − |c_k|²)/(2 r_k), |c_k|² = |w_k|² + 2 b_k (w_k·u) + b_k².
        let g3 = (self.k3 - n3 - 2.0 * self.b3 * s3) * self.inv_2r3;
        let g3_d = -(n3_d + 2.0 * self.b3 * s3_d) * self.inv_2r3;
        let g4 = (self.k4 - n4 - 2.0 * self.b4 * s4) * self.inv_2r4;
        let g4_d = -(n4_d + 2.0 * self.b4 * s4_d) * self.inv_2r4;
        let f = g3 * g3 * yy - 2.0 * g3 * g4 * xy + g4 * g4 * xx - xc * xc;
        let f_d =
            2.0 * g3 * g3_d * yy + g3 * g3 * yy_d - 2.0 * (g3_d * g4 + g3 * g4_d) * xy - 2.0 * g3 * g4 * xy_d
                + 2.0 * g4 * g4_d * xx
                + g4 * g4 * xx_d
                - 2.0 * xc * xc_d;
        (f, f_d)
    }

    /// A typical size of `F` (m⁴) for the geometry, for tolerances on it.
    pub fn scale(&self) -> f64 {
        let s = self.d3.max(self.d4).max(self.r3).max(self.r4);
        s.powi(4)
    }

    /// The platforms at a root of `F` at `ax`: the `ρ` of eq. (2) (or of eq. (3), whichever line is the
    /// better conditioned) at which the other equation's residual is below `tol` (metres), each pushed.
    pub fn platforms(&self, ax: &Axis, tol: f64, mut push: impl FnMut(Point)) {
        let u = ax.u;
        let (c3, c4) = (ax.p1 + self.b3 * u - self.a3, ax.p1 + self.b4 * u - self.a4);
        let x = c3 - c3.dot(&u) * u;
        let c4p = c4 - c4.dot(&u) * u;
        let y = self.cos34 * c4p - self.sin34 * u.cross(&c4p);
        let g3 = (self.d3 * self.d3 - self.r3 * self.r3 - c3.norm_squared()) / (2.0 * self.r3);
        let g4 = (self.d4 * self.d4 - self.r4 * self.r4 - c4.norm_squared()) / (2.0 * self.r4);
        let ((line, g), (check, h)) =
            if x.norm_squared() >= y.norm_squared() { ((x, g3), (y, g4)) } else { ((y, g4), (x, g3)) };
        let nn = line.norm_squared();
        if nn.is_nan() || nn <= 0.0 {
            return;
        }
        // The unit circle meets `line·ρ = g` at `(g·line ± √(|line|² − g²)·u × line)/|line|²`.
        let across = (nn - g * g).max(0.0).sqrt() * u.cross(&line);
        for sign in [1.0, -1.0] {
            let rho = (g * line + sign * across) / nn;
            if (check.dot(&rho) - h).abs() <= tol {
                push(Point { p1: ax.p1, u, r3_dir: rho });
            }
            if across == Vector3::zeros() {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::chain::Sweep;
    use super::*;
    use crate::kinematics::{LockedPair, Pose, closure_at};
    use crate::model::RobotModel;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// `F` vanishes at the axis of a true pose, whichever pair is locked, and its slope is that of its
        /// values.
        #[test]
        fn vanishes_at_a_true_pose_with_matching_slopes(
            pose in (-0.15..0.15f64, -0.15..0.15f64, -0.4..0.4f64, -0.8..0.8f64, -0.8..0.8f64, -1.5..1.5f64),
            pair in 0..6usize,
            x in 0.0..std::f64::consts::TAU,
        ) {
            let model = RobotModel::builtin();
            let (px, py, pz, r, p, w) = pose;
            let pose = Pose::from_array([px, py, pz, r, p, w]);
            let pair = LockedPair::ALL[pair];
            let closure = closure_at(&model, &pose, pair);
            let mut sweep = Sweep::new(&model, &closure);
            let res = sweep.resultant();
            // At the pose itself: P1 and the axis from the platform anchors.
            let [i, j] = pair.locked();
            let (p1, p2) = (pose.transform(&model.legs[i].platform_anchor),
                            pose.transform(&model.legs[j].platform_anchor));
            let u = (p2 - p1).normalize();
            let at_pose = Axis { p1, p1_d: Vector3::zeros(), u, u_d: Vector3::zeros() };
            prop_assert!(res.at(&at_pose).0.abs() <= 1e-12 * res.scale(), "F = {:e}", res.at(&at_pose).0);
            let mut rssr = Vec::new();
            sweep.rssr_loops(&mut rssr);
            let h = 1e-6;
            for lp in &rssr {
                let f = |t: f64| sweep.axis(lp, t).map(|ax| res.at(&ax));
                if let (Some((_, d)), Some((lo, _)), Some((hi, _))) = (f(x), f(x - h), f(x + h)) {
                    let num = (hi - lo) / (2.0 * h);
                    prop_assert!((d - num).abs() <= 1e-4 * (d.abs() + 1e-6 * res.scale()), "{d} vs {num}");
                }
            }
        }
    }
}
