//! The constraint line matrix of SPEC §2: the Plücker lines of the six constraint wrenches on the
//! platform when the four lengths are fixed and legs `i,j` are locked — the four legs along `h_k` through
//! `P_k`, and for each locked leg the line along its swing axis `u_k` through `P_k` (the force its locked
//! revolute pair can carry out of the leg plane).
//!
//! Rows are `[h; (P − t) × h]`: moments about the platform centre `t`. Shifting the reference point
//! multiplies the matrix by a unimodular block matrix, so the determinant is the same as with moments about
//! the world origin; with `t` it is also invariant under any rigid motion of the whole robot. The matrix is
//! also the Jacobian of the closure equations with respect to a platform twist, which is why its
//! determinant vanishes exactly at the parallel singularities.

use super::{LegState, LockedPair};
use crate::model::LEGS;
use nalgebra::{Matrix6, Vector3};

/// The line matrix and the two measures derived from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineMatrix {
    /// Rows `[h_k; (P_k − t) × h_k]` for k = 1..4, then `[u_i; …]`, `[u_j; …]` for the locked legs.
    pub matrix: Matrix6<f64>,
    /// Length used to make the moment rows dimensionless in [`LineMatrix::inverse_condition`].
    pub length: f64,
}

impl LineMatrix {
    /// `det`, in m³ (three moment columns): zero exactly at parallel singularities; its sign tells the
    /// side.
    pub fn determinant(&self) -> f64 {
        self.matrix.determinant()
    }

    /// The normalised measure: `σ_min / σ_max` of the line matrix with moments divided by the
    /// characteristic length. In [0, 1], 0 at a singularity, unit-consistent and frame-independent.
    pub fn inverse_condition(&self) -> f64 {
        let s = self.scaled().singular_values();
        let (lo, hi) = s.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        if hi > 0.0 { lo / hi } else { 0.0 }
    }

    /// [`LineMatrix::inverse_condition`] from the eigenvalues of the Gram matrix instead of an SVD: about
    /// 3× cheaper, accurate to ~1e-8 absolute (the square root of machine precision) — plenty for the
    /// tracker's threshold checks, which run at every step; reports use the SVD.
    pub fn inverse_condition_fast(&self) -> f64 {
        let m = self.scaled();
        inverse_condition_of_gram(m.transpose() * m).0
    }

    /// The matrix with its moment columns divided by the characteristic length.
    pub fn scaled(&self) -> Matrix6<f64> {
        let mut m = self.matrix;
        for r in 0..6 {
            for c in 3..6 {
                m[(r, c)] /= self.length;
            }
        }
        m
    }
}

/// [`LineMatrix::inverse_condition_fast`] from the Gram matrix `MᵀM` of the scaled matrix, with the
/// extreme eigenvalues `(λ_min, λ_max)` it divides.
pub fn inverse_condition_of_gram(gram: Matrix6<f64>) -> (f64, (f64, f64)) {
    let e = gram.symmetric_eigenvalues();
    let (lo, hi) = e.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    (if hi > 0.0 { (lo.max(0.0) / hi).sqrt() } else { 0.0 }, (lo, hi))
}

#[inline]
fn row(m: &mut Matrix6<f64>, r: usize, dir: &Vector3<f64>, arm: &Vector3<f64>) {
    let moment = arm.cross(dir);
    for c in 0..3 {
        m[(r, c)] = dir[c];
        m[(r, c + 3)] = moment[c];
    }
}

/// The line matrix of the legs `legs` (at a pose with platform centre `centre`) with `pair` locked.
pub fn line_matrix(
    legs: &[LegState; LEGS],
    centre: &Vector3<f64>,
    pair: LockedPair,
    length: f64,
) -> LineMatrix {
    let mut m = Matrix6::zeros();
    for (k, s) in legs.iter().enumerate() {
        row(&mut m, k, &s.direction, &(s.point - centre));
    }
    for (r, k) in pair.locked().into_iter().enumerate() {
        row(&mut m, 4 + r, &legs[k].swing_axis, &(legs[k].point - centre));
    }
    LineMatrix { matrix: m, length }
}
