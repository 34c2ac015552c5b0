//! The smallest margin along a motion, without computing every step's margin exactly.
//!
//! A motion's margin is the smallest `σ_min/σ_max` of the scaled line matrix `M` over its steps
//! ([`LineMatrix::inverse_condition_fast`]: the eigenvalues of the 6×6 Gram matrix `G = MᵀM`, the largest
//! single cost of a roadmap build). ValidPath needs two things of it: at every step, whether the margin is
//! below the floor (the step is then `singular`), and at the end, the minimum. Neither needs most steps'
//! margins exactly:
//! - **The floor, at every step, by an inertia test.** With `U ≥ λ_max(G)`, a successful factorisation
//!   `G − r²·U·I = L·D·Lᵀ` with `D > 0` shows `λ_min(G) > r²·λ_max(G)`, that is `margin > r`. With
//!   `r` = floor + [`SLACK`] it proves the step above the floor; only a step it cannot prove is computed
//!   exactly there.
//! - **The minimum, once, at the end.** The proved steps wait (up to [`PENDING`] of them); at the end the one
//!   with the smallest estimated margin is computed exactly, and every other is proved above that minimum
//!   plus the slack by the same test, or computed exactly where the test cannot tell. A motion that fails
//!   later never computes the margins of its steps at all.
//!
//! `U` is the cheapest bound that proves the step: for the floor, the trace (no iterations), which
//! suffices for all but steps close to the floor; for the minimum, Weyl's bound
//! `λ_max(G) ≤ λ_max(A) + ‖G − A‖_F` from `A`, the last step computed exactly. Where that is too loose, the
//! Rayleigh quotient of a few power iterations (from the last step's vector), raised by a small factor and
//! checked by the same test (`U·I − G` positive definite). The estimate, which only orders the work, is a
//! Rayleigh quotient of inverse iteration on the floor test's own factors. The slack is far above the
//! rounding of the computed margins and of the factorisations (about 1e-13 at the path check's floor of
//! 0.02), so every margin that could be the minimum is computed exactly: the minimum, and every decision
//! against the floor, are bit for bit those of computing every step.
//!
//! Knows the line matrix; nothing of limits, forces or the motion's steps.

use crate::kinematics::{LineMatrix, inverse_condition_of_gram};
use nalgebra::{Matrix6, Vector6};

/// How far above the floor, or the minimum so far, a step not computed exactly is proved to be.
pub const SLACK: f64 = 1e-9;

/// Steps proved above the floor that wait for the minimum; a longer motion settles them in batches.
pub const PENDING: usize = 8;

/// The margins of a motion's steps: the floor decided at each, the minimum at the end.
#[derive(Debug, Clone)]
pub struct Lowest {
    floor: f64,
    /// The smallest exactly computed margin so far (`+∞` before the first).
    exact: f64,
    /// The last exactly computed step: its Gram matrix and `λ_max`, for Weyl's bound on its neighbours'.
    anchor: Option<(Matrix6<f64>, f64)>,
    /// Eigenvector estimates of `λ_max` and `λ_min` from the last iterations, where the next start (a step
    /// moves them little).
    top: Vector6<f64>,
    bottom: Vector6<f64>,
    pending: [Proved; PENDING],
    len: usize,
}

/// A step proved above the floor, whose margin is not computed yet.
#[derive(Debug, Clone, Copy)]
struct Proved {
    gram: Matrix6<f64>,
    /// The trace of `gram`: an upper bound on its `λ_max`.
    trace: f64,
    /// An estimate of the margin, to settle the smallest first.
    estimate: f64,
}

impl Lowest {
    /// No steps yet, against the floor `floor` (the path check's singular threshold).
    pub fn new(floor: f64) -> Self {
        let none = Proved { gram: Matrix6::zeros(), trace: 0.0, estimate: 0.0 };
        let start = Vector6::from(START);
        let pending = [none; PENDING];
        Self { floor, exact: f64::INFINITY, anchor: None, top: start, bottom: start, pending, len: 0 }
    }

    /// Takes one step's line matrix: whether its margin is below the floor (exactly as computing it would
    /// say).
    pub fn below_floor(&mut self, lm: &LineMatrix) -> bool {
        let scaled = lm.scaled();
        let gram = scaled.transpose() * scaled;
        let r = self.floor + SLACK;
        let trace = gram.trace();
        // The trace first (no iterations), then a tight bound on λ_max.
        let test = |shift: f64| Ldl::of(&gram, shift).map(|ldl| (ldl, shift));
        let proved = test(r * r * trace).or_else(|| test(r * r * upper_bound(&gram, trace, &mut self.top)));
        let Some((ldl, shift)) = proved else {
            let m = self.compute(&gram);
            return m < self.floor;
        };
        // A cold start (the motion's first step) needs more iterations than the last step's vector.
        let iterations = if self.bottom == Vector6::from(START) { 4 } else { 1 };
        let lowest = ldl.smallest_eigenvalue(shift, &mut self.bottom, iterations);
        if self.len == PENDING {
            self.settle();
        }
        self.pending[self.len] = Proved { gram, trace, estimate: (lowest / trace).max(0.0).sqrt() };
        self.len += 1;
        false
    }

    /// The smallest margin of the steps taken (`+∞` for none), bit for bit the minimum of every step's
    /// [`LineMatrix::inverse_condition_fast`].
    pub fn minimum(&mut self) -> f64 {
        self.settle();
        self.exact
    }

    /// A step's margin computed exactly; it becomes the anchor.
    fn compute(&mut self, gram: &Matrix6<f64>) -> f64 {
        let (m, (_, hi)) = inverse_condition_of_gram(*gram);
        self.anchor = Some((*gram, hi));
        self.exact = self.exact.min(m);
        m
    }

    /// Computes the waiting steps' margins where they could be the minimum, the smallest estimate first.
    fn settle(&mut self) {
        let mut order: [usize; PENDING] = std::array::from_fn(|k| k);
        let order = &mut order[..self.len];
        order.sort_unstable_by(|&a, &b| self.pending[a].estimate.total_cmp(&self.pending[b].estimate));
        for &k in order.iter() {
            let p = self.pending[k];
            if !self.above_minimum(&p) {
                self.compute(&p.gram);
            }
        }
        self.len = 0;
    }

    /// Whether a waiting step's margin is proved above the minimum so far plus the slack: with Weyl's bound
    /// on `λ_max` from the anchor first (cheap), then with a tight one.
    fn above_minimum(&mut self, p: &Proved) -> bool {
        let r = self.exact + SLACK;
        if !r.is_finite() {
            return false;
        }
        let weyl = self.anchor.as_ref().map_or(p.trace, |(a, hi)| {
            // λ_max(G) ≤ λ_max(A) + ‖G − A‖₂ ≤ λ_max(A) + ‖G − A‖_F, raised past the rounding of both.
            ((hi + (p.gram - a).norm()) * (1.0 + 1e-12)).min(p.trace)
        });
        Ldl::of(&p.gram, r * r * weyl).is_some()
            || Ldl::of(&p.gram, r * r * upper_bound(&p.gram, p.trace, &mut self.top)).is_some()
    }
}

/// A start vector for the iterations: no symmetry of the line matrix makes it orthogonal to an eigenvector.
const START: [f64; 6] = [0.8, -0.55, 0.62, 0.37, -0.71, 0.45];

/// A proved upper bound on `λ_max` of a positive semi-definite `gram`, within a small factor of it, by power
/// iteration from `v` (left at the new estimate of the eigenvector); else its trace `trace`.
fn upper_bound(gram: &Matrix6<f64>, trace: f64, v: &mut Vector6<f64>) -> f64 {
    // The Rayleigh quotient is at most λ_max; raised a little it is above it once the iteration has
    // converged, which `U·I − G` positive definite proves. From the last step's vector one or two
    // iterations do; from a cold start, more.
    for (iterations, raise) in [(2, 1e-6), (4, 1e-6), (8, 1e-4), (16, 1e-2)] {
        let mut rayleigh = 0.0;
        for _ in 0..iterations {
            let w = gram * *v;
            rayleigh = v.dot(&w) / v.norm_squared();
            *v = w / w.norm();
        }
        let u = rayleigh * (1.0 + raise);
        if u >= trace {
            break;
        }
        if Ldl::of(&(-gram), -u).is_some() {
            return u;
        }
    }
    *v = Vector6::from(START);
    trace
}

/// The factorisation `A − shift·I = L·D·Lᵀ` of a symmetric 6×6 matrix with every pivot positive: it exists
/// exactly when `A − shift·I` is positive definite.
struct Ldl {
    /// `L` below the diagonal, `D` on it.
    f: Matrix6<f64>,
}

impl Ldl {
    /// `None` where a pivot is not positive (or the shift is not finite).
    fn of(a: &Matrix6<f64>, shift: f64) -> Option<Self> {
        if !shift.is_finite() {
            return None;
        }
        let mut f = Matrix6::zeros();
        for j in 0..6 {
            let mut d = a[(j, j)] - shift;
            for k in 0..j {
                d -= f[(j, k)] * f[(j, k)] * f[(k, k)];
            }
            // Not positive, or NaN.
            if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return None;
            }
            f[(j, j)] = d;
            for i in j + 1..6 {
                let mut s = a[(i, j)];
                for k in 0..j {
                    s -= f[(i, k)] * f[(j, k)] * f[(k, k)];
                }
                f[(i, j)] = s / d;
            }
        }
        Some(Self { f })
    }

    /// `x` with `(A − shift·I)·x = b`.
    fn solve(&self, b: &Vector6<f64>) -> Vector6<f64> {
        let f = &self.f;
        let mut x = *b;
        for i in 0..6 {
            for k in 0..i {
                x[i] -= f[(i, k)] * x[k];
            }
        }
        for i in 0..6 {
            x[i] /= f[(i, i)];
        }
        for i in (0..6).rev() {
            for k in i + 1..6 {
                x[i] -= f[(k, i)] * x[k];
            }
        }
        x
    }

    /// An estimate of `λ_min(A)` (from above): the Rayleigh quotient of `(A − shift·I)⁻¹` after inverse
    /// iteration from `v` (left at the new estimate of the eigenvector).
    fn smallest_eigenvalue(&self, shift: f64, v: &mut Vector6<f64>, iterations: usize) -> f64 {
        let mut inverse = 0.0;
        for _ in 0..iterations {
            let w = self.solve(v);
            // vᵀ(A − s·I)⁻¹v / vᵀv ≈ 1/(λ_min − s).
            inverse = v.dot(&w) / v.norm_squared();
            *v = w / w.norm();
        }
        shift + 1.0 / inverse
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{LockedPair, Pose, leg_states, line_matrix};
    use crate::model::RobotModel;
    use proptest::prelude::*;

    /// The line matrices along a straight move from `a` to `b` (offsets from home, in units of the box
    /// below).
    fn along(a: &[f64; 6], b: &[f64; 6], pair: LockedPair, steps: usize) -> Vec<LineMatrix> {
        let model = RobotModel::builtin();
        let (h, s) = (model.home.to_array(), [0.04, 0.04, 0.02, 0.15, 0.15, 0.15]);
        (0..=steps)
            .map(|k| {
                let t = k as f64 / steps as f64;
                let q =
                    Pose::from_array(std::array::from_fn(|i| h[i] + s[i] * ((1.0 - t) * a[i] + t * b[i])));
                line_matrix(&leg_states(&model, &q), &q.translation, pair, model.characteristic_length())
            })
            .collect()
    }

    /// Feeds `lines` to a `Lowest` against `floor` until a step is below it: the minimum and how many steps
    /// were taken.
    fn feed(lines: &[LineMatrix], floor: f64) -> (f64, usize) {
        let mut lowest = Lowest::new(floor);
        let taken = lines.iter().position(|lm| lowest.below_floor(lm)).map_or(lines.len(), |k| k + 1);
        (lowest.minimum(), taken)
    }

    #[test]
    fn a_step_below_the_floor_stops_the_motion_there() {
        let lines = along(&[0.9, -0.8, 0.5, 0.7, -0.6, 0.8], &[0.0; 6], LockedPair::ALL[0], 50);
        let exact: Vec<f64> = lines.iter().map(LineMatrix::inverse_condition_fast).collect();
        let floor = (exact[0] + exact[50]) / 2.0;
        let first = exact.iter().position(|&m| m < floor);
        let (_, taken) = feed(&lines, floor);
        assert_eq!(Some(taken - 1), first, "{exact:?}");
    }

    #[test]
    fn an_upper_bound_is_above_the_largest_eigenvalue_and_near_it() {
        let lines = along(
            &[0.3, 0.2, -0.4, 0.5, -0.1, 0.6],
            &[-0.7, 0.4, 0.1, -0.2, 0.9, -0.5],
            LockedPair::ALL[3],
            20,
        );
        for lm in &lines {
            let s = lm.scaled();
            let g = s.transpose() * s;
            let hi = g.symmetric_eigenvalues().max();
            let u = upper_bound(&g, g.trace(), &mut Vector6::from(START));
            let e = g.symmetric_eigenvalues();
            assert!(u >= hi && u <= hi * 1.031, "{u} against λ_max {hi}: {e}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Along a straight move of the platform, the minimum `Lowest` keeps is bit for bit the minimum of
        /// every step's margin, and it stops at the first step below the floor, as computing every step
        /// would.
        #[test]
        fn the_minimum_and_the_floor_are_those_of_every_step(a in prop::array::uniform6(-1.0f64..1.0),
                                             b in prop::array::uniform6(-1.0f64..1.0),
                                             p in 0usize..6, steps in 2usize..60, floor in 0.0f64..0.3) {
            let lines = along(&a, &b, LockedPair::ALL[p], steps);
            let exact: Vec<f64> = lines.iter().map(LineMatrix::inverse_condition_fast).collect();
            let stop = exact.iter().position(|&m| m < floor).map_or(exact.len(), |k| k + 1);
            let every = exact[..stop].iter().fold(f64::INFINITY, |m, &v| m.min(v));
            let (minimum, taken) = feed(&lines, floor);
            prop_assert_eq!(taken, stop);
            prop_assert_eq!(minimum.to_bits(), every.to_bits());
        }
    }
}
