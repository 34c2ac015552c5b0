//! The smallest margin along a motion, without computing every step's margin exactly.
//!
//! A motion's margin is the smallest `σ_min/σ_max` of the scaled line matrix `M` over its steps
//! ([`LineMatrix::inverse_condition_fast`]: the eigenvalues of the 6×6 Gram matrix `G = MᵀM` at every step,
//! the largest single cost of a roadmap build). Only the minimum is kept, so a step whose margin is provably
//! above the minimum so far changes nothing and need not be computed exactly. The proof is an inertia test:
//! with `r` the minimum so far plus [`SLACK`] and `U ≥ λ_max(G)`, a successful Cholesky factorisation of
//! `G − r²·U·I` shows `λ_min(G) > r²·λ_max(G)`, that is `margin > r`. `U` is the smaller of `trace G` and
//! `(σ_max(A) + ‖M − A‖_F)²` (Weyl's inequality from `A`, the last step computed exactly), which stays
//! within a few per cent of `λ_max` near `A`. The slack is far above the rounding of the computed margins and
//! of the factorisation (about 1e-13 at the path check's floor of 0.02), so every margin that could be the
//! minimum is computed exactly: the minimum, and every decision against the floor, are bit for bit those of
//! computing every step.
//!
//! Knows the line matrix; nothing of limits, forces or the motion's steps.

use crate::kinematics::{LineMatrix, inverse_condition_of_gram};
use nalgebra::Matrix6;

/// How far above the minimum so far a skipped step's margin is proved to be.
pub const SLACK: f64 = 1e-9;

/// The smallest margin seen along a motion.
#[derive(Debug, Clone, Copy)]
pub struct Lowest {
    /// The smallest exactly computed margin so far (`+∞` before the first step).
    pub margin: f64,
    /// The last exactly computed step: its scaled matrix and `σ_max`.
    anchor: Option<(Matrix6<f64>, f64)>,
}

impl Default for Lowest {
    fn default() -> Self {
        Self { margin: f64::INFINITY, anchor: None }
    }
}

impl Lowest {
    /// Takes one step's line matrix: `Some(margin)` where it was computed exactly (it may be the new
    /// minimum), `None` where it is provably above the minimum so far (and so above any floor that passed).
    pub fn step(&mut self, lm: &LineMatrix) -> Option<f64> {
        let scaled = lm.scaled();
        let gram = scaled.transpose() * scaled;
        if let Some((a, hi)) = &self.anchor
            && above(&gram, (self.margin + SLACK).powi(2) * upper(&gram, hi + (scaled - a).norm()))
        {
            return None;
        }
        let (m, (_, hi)) = inverse_condition_of_gram(gram);
        self.anchor = Some((scaled, hi.max(0.0).sqrt()));
        self.margin = self.margin.min(m);
        Some(m)
    }
}

/// An upper bound on `λ_max(G)`: its trace, or the square of a bound on `σ_max`.
fn upper(gram: &Matrix6<f64>, sigma_max: f64) -> f64 {
    gram.trace().min(sigma_max * sigma_max)
}

/// Whether `G − shift·I` is positive definite (its Cholesky factorisation succeeds), for a finite shift.
fn above(gram: &Matrix6<f64>, shift: f64) -> bool {
    shift.is_finite() && (gram - Matrix6::identity() * shift).cholesky().is_some()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{LockedPair, Pose, leg_states, line_matrix};
    use crate::model::RobotModel;
    use proptest::prelude::*;

    /// The margins along a straight move from `a` to `b` (offsets from home, in units of the box below), fed
    /// to a `Lowest`: the exact margins, and how many steps it skipped.
    fn along(a: &[f64; 6], b: &[f64; 6], pair: LockedPair, steps: usize) -> (Lowest, Vec<f64>, usize) {
        let model = RobotModel::builtin();
        let (h, s) = (model.home.to_array(), [0.04, 0.04, 0.02, 0.15, 0.15, 0.15]);
        let (mut lowest, mut exact, mut skipped) = (Lowest::default(), Vec::new(), 0);
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let q = Pose::from_array(std::array::from_fn(|i| h[i] + s[i] * ((1.0 - t) * a[i] + t * b[i])));
            let lm =
                line_matrix(&leg_states(&model, &q), &q.translation, pair, model.characteristic_length());
            let m = lm.inverse_condition_fast();
            match lowest.step(&lm) {
                Some(got) => assert_eq!(got.to_bits(), m.to_bits()),
                None => {
                    assert!(m > lowest.margin, "skipped {m} <= {}", lowest.margin);
                    skipped += 1;
                }
            }
            exact.push(m);
        }
        (lowest, exact, skipped)
    }

    #[test]
    fn steps_above_the_minimum_are_skipped() {
        // Away from the minimum at the start, towards home: the margin grows, and most steps are proved.
        let (_, exact, skipped) = along(&[0.9, -0.8, 0.5, 0.7, -0.6, 0.8], &[0.0; 6], LockedPair::ALL[0], 50);
        assert!(exact[0] < exact[50], "{exact:?}");
        assert!(skipped > 10, "{skipped} of 50 skipped");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Along a straight move of the platform, the minimum `Lowest` keeps is bit for bit the minimum of
        /// every step's margin, and every step it skips is above that minimum.
        #[test]
        fn the_minimum_is_that_of_every_step(a in prop::array::uniform6(-1.0f64..1.0),
                                             b in prop::array::uniform6(-1.0f64..1.0),
                                             p in 0usize..6, steps in 2usize..60) {
            let (lowest, exact, _) = along(&a, &b, LockedPair::ALL[p], steps);
            let every = exact.iter().fold(f64::INFINITY, |m, &v| m.min(v));
            prop_assert_eq!(lowest.margin.to_bits(), every.to_bits());
        }
    }
}
