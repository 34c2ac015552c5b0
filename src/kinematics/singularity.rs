//! Singularity measures of the 2RS-2US structure (paper §II-B) at a pose with a locked pair.
//!
//! - `k1`, `k2`, `n` (eqs. 10–25): the 2×2 system (22) `m · (θ̇1, θ̇3) = 0`, rows eqs. (11)–(12), columns the
//!   coefficients of `θ̇1` (after eliminating `θ̇2` with eq. 21) and `θ̇3`; `k1 = |m1|/|m2|`,
//!   `k2 = |m1||m2|/|m1·m2|`, `n = k1/(k1 − 1)^4 + (k2 − 1)`. Singular when `k1 → 0`, `k1 → ∞` or
//!   `k2 → 1`; `n` grows away from singularities. Roles (SPEC §2): leg `i` is the paper's leg 1, `j` its leg 2,
//!   the released legs in increasing order its legs 3 and 4.
//!   Where it breaks down: eq. (21) divides by `u3 · (u2 × h2)`; when `u3`, `u2`, `h2` are coplanar (an
//!   RSSR-loop singularity) `k1`, `k2`, `n` are undefined and reported as `None` with `rssr_singular`.
//!   Eq. (19) divides by `|q × u3|`, which vanishes when `P1`, `P2`, `A2` are collinear: also `None`.
//!   `n` is infinite where `k1 = 1` exactly. The measure depends on which leg plays which role.
//! - The line matrix (SPEC §2): `line_det` (m³) and the normalised `inv_cond` ∈ [0, 1], the one the
//!   planner uses for thresholds and heatmaps: frame-independent, role-independent, unit-consistent.

use super::{LegState, LockedPair, Pose, leg_states, line_matrix};
use crate::model::{LEGS, RobotModel};
use nalgebra::{Matrix2, Vector3};

/// The paper's measures at one pose (eqs. 22–25): defined together, or not at all.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperMeasures {
    /// The 2×2 matrix `m` of eq. (22).
    pub m: Matrix2<f64>,
    /// `k1 = |m1|/|m2|` (eq. 24): singular as it goes to 0 or to infinity.
    pub k1: f64,
    /// `k2 = |m1||m2|/|m1·m2|` (eq. 24): singular as it goes to 1.
    pub k2: f64,
    /// `n = k1/(k1 − 1)^4 + (k2 − 1)` (eq. 25): it grows away from singularities (infinite where `k1 = 1`).
    pub n: f64,
}

/// All singularity measures at one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Singularity {
    /// The paper's `m`, `k1`, `k2`, `n`; `None` where eq. (21) or (19) is undefined.
    pub paper: Option<PaperMeasures>,
    /// True when `u3`, `u2`, `h2` are coplanar (eq. 21 undefined).
    pub rssr_singular: bool,
    /// Determinant of the line matrix (m³).
    pub line_det: f64,
    /// `σ_min/σ_max` of the line matrix with moments over the platform radius.
    pub inv_cond: f64,
}

/// Below this `|u3 · (u2 × h2)|` eq. (21) is treated as undefined.
const RSSR_EPS: f64 = 1e-9;

/// Every measure at `pose` with `pair` locked.
pub fn singularity(model: &RobotModel, pose: &Pose, pair: LockedPair) -> Singularity {
    let legs = leg_states(model, pose);
    let lm = line_matrix(&legs, &pose.translation, pair, model.characteristic_length());
    let m = paper_matrix(model, &legs, pair);
    let rssr_singular = matches!(m, Err(PaperBreakdown::Rssr));
    let paper = m.ok().map(|m| {
        let (k1, k2) = k_parameters(&m);
        PaperMeasures { m, k1, k2, n: objective_n(k1, k2) }
    });
    Singularity { paper, rssr_singular, line_det: lm.determinant(), inv_cond: lm.inverse_condition() }
}

impl Singularity {
    /// The paper's `n` where it is defined and finite (what reports and series show).
    pub fn finite_n(&self) -> Option<f64> {
        self.paper.map(|p| p.n).filter(|n| n.is_finite())
    }
}

/// The paper's `n` (eq. 25) alone, as [`singularity`] gives it (`None` where it is undefined), without the
/// line matrix's SVD and determinant: what a maneuver's cost needs, twice per valid maneuver.
pub fn paper_n(model: &RobotModel, pose: &Pose, pair: LockedPair) -> Option<f64> {
    let m = paper_matrix(model, &leg_states(model, pose), pair).ok()?;
    let (k1, k2) = k_parameters(&m);
    Some(objective_n(k1, k2))
}

/// `k1`, `k2` of eq. (24) from the columns of `m`.
pub fn k_parameters(m: &Matrix2<f64>) -> (f64, f64) {
    let m1 = m.column(0);
    let m2 = m.column(1);
    let (n1, n2) = (m1.norm(), m2.norm());
    (n1 / n2, n1 * n2 / m1.dot(&m2).abs())
}

/// Eq. (25).
pub fn objective_n(k1: f64, k2: f64) -> f64 {
    k1 / (k1 - 1.0).powi(4) + (k2 - 1.0)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum PaperBreakdown {
    /// `u3`, `u2`, `h2` coplanar: eq. (21) undefined.
    Rssr,
    /// `q ∥ u3`: the frame (v3, w3) of eq. (19) undefined.
    Frame,
}

/// The matrix `m` of eq. (22), by eqs. (13)–(21).
fn paper_matrix(
    model: &RobotModel,
    legs: &[LegState; LEGS],
    pair: LockedPair,
) -> Result<Matrix2<f64>, PaperBreakdown> {
    let [i, j] = pair.locked();
    let [k, l] = pair.released();
    let (s1, s2, s3, s4) = (&legs[i], &legs[j], &legs[k], &legs[l]);
    let a2 = model.legs[j].base_anchor;
    let (p1, p2, p3, p4) = (s1.point, s2.point, s3.point, s4.point);
    let a = (p2 - p1).norm();
    let u3 = (p2 - p1) / a;
    let q_vec = p1 - a2;
    let q = q_vec.normalize();
    let qxu = q.cross(&u3);
    if qxu.norm() < 1e-12 {
        return Err(PaperBreakdown::Frame);
    }
    let v3 = qxu.normalize();
    let w3 = u3.cross(&v3);
    // Eqs. (13), (14): tip velocities of the locked legs per unit θ̇.
    let t1 = s1.length * s1.swing_axis.cross(&s1.direction);
    let t2 = s2.length * s2.swing_axis.cross(&s2.direction);
    // Eq. (21): θ̇2 = ρ θ̇1.
    let den = u3.dot(&t2);
    if (u3.dot(&s2.swing_axis.cross(&s2.direction))).abs() < RSSR_EPS {
        return Err(PaperBreakdown::Rssr);
    }
    let rho = u3.dot(&t1) / den;
    // Eqs. (17)–(20) per unit θ̇1.
    let u3_dot = (rho * t2 - t1) / a;
    let q_dot = (t1 - q.dot(&t1) * q) / q_vec.norm();
    let raw = q_dot.cross(&u3) + q.cross(&u3_dot);
    let v3_dot = (raw - v3.dot(&raw) * v3) / qxu.norm();
    let w3_dot = u3_dot.cross(&v3) + u3.cross(&v3_dot);
    // Eqs. (15), (16) split into the θ̇1 and θ̇3 columns, dotted with h3, h4 (eqs. 11, 12).
    let column = |p: Vector3<f64>, h: &Vector3<f64>| {
        let b = (p - p1).dot(&u3);
        let radius = p - (p1 + b * u3);
        let r = radius.norm();
        let (c, s) = (radius.dot(&v3) / r, radius.dot(&w3) / r);
        let theta1 = t1 + (b / a) * (rho * t2 - t1) + r * (c * v3_dot + s * w3_dot);
        let theta3 = u3.cross(&radius);
        (h.dot(&theta1), h.dot(&theta3))
    };
    let (m11, m12) = column(p3, &s3.direction);
    let (m21, m22) = column(p4, &s4.direction);
    Ok(Matrix2::new(m11, m12, m21, m22))
}
