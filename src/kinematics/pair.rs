//! A locked pair `i,j` (SPEC §2): the two legs whose brakes hold, and the roles of the paper's eqs. (1)–(25).

use std::fmt;
use std::str::FromStr;

/// Two locked legs, stored 0-based with `i < j`; written 1-based (`1,2`) at every boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LockedPair {
    i: usize,
    j: usize,
}

impl LockedPair {
    /// The six pairs in the order of SPEC §2: 12 13 14 23 24 34.
    pub const ALL: [LockedPair; 6] = [
        LockedPair { i: 0, j: 1 },
        LockedPair { i: 0, j: 2 },
        LockedPair { i: 0, j: 3 },
        LockedPair { i: 1, j: 2 },
        LockedPair { i: 1, j: 3 },
        LockedPair { i: 2, j: 3 },
    ];

    /// The pair of two distinct 0-based legs (in any order); `None` if equal or out of range.
    pub fn new(a: usize, b: usize) -> Option<Self> {
        (a != b && a < 4 && b < 4).then(|| Self { i: a.min(b), j: a.max(b) })
    }

    /// The pair that holds when exactly two legs are free (`free[k]`: leg `k`'s joint released); `None`
    /// when not exactly two are (the structure is rigid, or has too many degrees of freedom).
    pub fn of_free(free: [bool; 4]) -> Option<Self> {
        if free.iter().filter(|&&f| f).count() != 2 {
            return None;
        }
        let mut held = (0..4).filter(|&k| !free[k]);
        Self::new(held.next()?, held.next()?)
    }

    /// The locked legs, 0-based, `i < j`: the paper's legs 1 and 2.
    pub fn locked(self) -> [usize; 2] {
        [self.i, self.j]
    }

    /// The released legs, 0-based, increasing: the paper's legs 3 and 4.
    pub fn released(self) -> [usize; 2] {
        let mut r = [0; 2];
        let mut n = 0;
        for k in 0..4 {
            if k != self.i && k != self.j {
                r[n] = k;
                n += 1;
            }
        }
        r
    }

    /// The complementary pair (the released legs).
    pub fn complement(self) -> Self {
        let [k, l] = self.released();
        Self { i: k, j: l }
    }

    /// Whether 0-based leg `k` is locked.
    pub fn is_locked(self, k: usize) -> bool {
        k == self.i || k == self.j
    }

    /// The pair of two distinct 1-based legs as written in files (in any order); `None` if equal or not
    /// from 1 to 4.
    pub fn from_one_based([a, b]: [usize; 2]) -> Option<Self> {
        Self::new(a.checked_sub(1)?, b.checked_sub(1)?)
    }

    /// 1-based, as in files and on the command line.
    pub fn one_based(self) -> [usize; 2] {
        [self.i + 1, self.j + 1]
    }
}

impl fmt::Display for LockedPair {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{}", self.i + 1, self.j + 1)
    }
}

/// Why a text is not a locked pair.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("'{text}' is not a locked pair: write two different legs from 1 to 4 as i,j (e.g. 1,2)")]
pub struct ParsePairError {
    /// The text as given.
    pub text: String,
}

impl FromStr for LockedPair {
    type Err = ParsePairError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || ParsePairError { text: s.to_string() };
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let [a, b] = parts.as_slice() else { return Err(err()) };
        let a: usize = a.parse().map_err(|_| err())?;
        let b: usize = b.parse().map_err(|_| err())?;
        if !(1..=4).contains(&a) || !(1..=4).contains(&b) {
            return Err(err());
        }
        Self::new(a - 1, b - 1).ok_or_else(err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn of_free_names_the_held_pair_exactly_when_two_legs_are_free() {
        for bits in 0u8..16 {
            let free: [bool; 4] = std::array::from_fn(|k| bits & (1 << k) != 0);
            let pair = LockedPair::of_free(free);
            assert_eq!(pair.is_some(), bits.count_ones() == 2, "{free:?}");
            if let Some(p) = pair {
                assert!((0..4).all(|k| p.is_locked(k) != free[k]), "{free:?} gave {p}");
            }
        }
    }
}
