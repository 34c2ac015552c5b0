//! The 6×6 LU factorisation with partial pivoting that the forward kinematics' Newton steps and the statics
//! solve at every tracking step: operation for operation nalgebra's `LU` (0.35), so the same pivots, the
//! same roundings and the same bits, without its views of dynamic size, which at 6×6 cost more than the
//! arithmetic (a tenth of a roadmap build went to them).
//!
//! What "the same" rests on: nalgebra picks the first largest `|a|` of the column as the pivot, skips a
//! column whose pivot is zero, scales the column below the pivot by `1/pivot`, and updates the rest with
//! `y + (−p)·c` (its `axpy` with unit factors, which round as `y − p·c`); the solves run column by column
//! in the same way. A property test holds the two to the bit on random, tied and rank-deficient matrices.
//!
//! Knows a 6×6 matrix of `f64`; nothing of legs or poses.

use nalgebra::{Matrix6, Vector6};

/// `P·A = L·U`, with `L` (unit diagonal) below the diagonal of `lu` and `U` on and above it.
#[derive(Debug, Clone, Copy)]
pub struct Lu6 {
    lu: Matrix6<f64>,
    /// Row `k` was swapped with row `swaps[k]` at step `k` (itself where it was not).
    swaps: [usize; 6],
    /// An odd number of swaps.
    odd: bool,
}

impl Lu6 {
    /// Factorises `a`.
    #[inline]
    pub fn new(mut a: Matrix6<f64>) -> Self {
        let mut swaps = [0, 1, 2, 3, 4, 5];
        let mut odd = false;
        for i in 0..6 {
            let piv = pivot(&a, i);
            let diag = a[(piv, i)];
            if diag == 0.0 {
                continue;
            }
            if piv != i {
                swaps[i] = piv;
                odd = !odd;
                for c in 0..=i {
                    a.swap((i, c), (piv, c));
                }
            }
            let inv = 1.0 / diag;
            for r in i + 1..6 {
                a[(r, i)] *= inv;
            }
            for k in i + 1..6 {
                if piv != i {
                    a.swap((i, k), (piv, k));
                }
                let p = a[(i, k)];
                for r in i + 1..6 {
                    a[(r, k)] -= p * a[(r, i)];
                }
            }
        }
        Self { lu: a, swaps, odd }
    }

    /// The `k`-th diagonal entry of `U`.
    #[inline]
    pub fn pivot(&self, k: usize) -> f64 {
        self.lu[(k, k)]
    }

    /// `det A`: the product of `U`'s diagonal in order, times the swaps' sign.
    #[inline]
    pub fn determinant(&self) -> f64 {
        let d = (0..6).fold(1.0, |d, k| d * self.lu[(k, k)]);
        if self.odd { -d } else { d }
    }

    /// `x` with `A·x = b`; `None` where a pivot of `U` is zero.
    #[inline]
    pub fn solve(&self, b: &Vector6<f64>) -> Option<Vector6<f64>> {
        let mut x = *b;
        for (i, &s) in self.swaps.iter().enumerate() {
            x.swap_rows(i, s);
        }
        for i in 0..5 {
            let c = x[i];
            for j in i + 1..6 {
                x[j] -= c * self.lu[(j, i)];
            }
        }
        for i in (0..6).rev() {
            let d = self.lu[(i, i)];
            if d == 0.0 {
                return None;
            }
            let c = x[i] / d;
            x[i] = c;
            for j in 0..i {
                x[j] -= c * self.lu[(j, i)];
            }
        }
        Some(x)
    }
}

/// The row of the first largest `|a[(r, i)]|` for `r ≥ i`.
#[inline]
fn pivot(a: &Matrix6<f64>, i: usize) -> usize {
    let (mut piv, mut max) = (i, a[(i, i)].abs());
    for r in i + 1..6 {
        let v = a[(r, i)].abs();
        if v > max {
            (piv, max) = (r, v);
        }
    }
    piv
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn bits(v: impl IntoIterator<Item = f64>) -> Vec<u64> {
        v.into_iter().map(f64::to_bits).collect()
    }

    /// A matrix from 36 entries, with ties, zero columns and repeated rows made likely by `kinds`.
    fn matrix(entries: &[f64; 36], kinds: &[u8; 6]) -> Matrix6<f64> {
        let mut m = Matrix6::from_column_slice(entries);
        for (c, &k) in kinds.iter().enumerate() {
            match k {
                1 => m.column_mut(c).fill(0.0),
                2 => {
                    let v = m[(0, c)];
                    m.column_mut(c).fill(v);
                }
                3 if c > 0 => {
                    let prev = m.column(c - 1).into_owned();
                    m.set_column(c, &prev);
                }
                4 => {
                    let row = m.row(c).into_owned();
                    m.set_row((c + 1) % 6, &row);
                }
                _ => {}
            }
        }
        m
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// The factors, the determinant and the solution are nalgebra's, bit for bit.
        #[test]
        fn the_same_bits_as_nalgebra(entries in prop::collection::vec(-3.0f64..3.0, 36),
                                     kinds in prop::array::uniform6(0u8..8),
                                     b in prop::array::uniform6(-3.0f64..3.0),
                                     exponent in -30i32..30) {
            let all: [f64; 36] = entries.try_into().expect("36 entries");
            let m = matrix(&all, &kinds) * 2f64.powi(exponent);
            let b = Vector6::from(b);
            let (ours, theirs) = (Lu6::new(m), m.lu());
            let (l, u) = (theirs.l(), theirs.u());
            let below = |r: usize, c: usize| if r > c { l[(r, c)] } else { u[(r, c)] };
            let packed: Vec<f64> = (0..36).map(|k| below(k % 6, k / 6)).collect();
            prop_assert_eq!(bits(ours.lu.iter().copied()), bits(packed));
            prop_assert_eq!(ours.determinant().to_bits(), theirs.determinant().to_bits());
            match (ours.solve(&b), theirs.solve(&b)) {
                (Some(x), Some(y)) => prop_assert_eq!(bits(x.iter().copied()), bits(y.iter().copied())),
                (None, None) => {}
                (x, y) => prop_assert!(false, "{x:?} against {y:?}"),
            }
        }
    }
}
