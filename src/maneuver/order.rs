//! Maneuver orders `[i,j,k,l]` (Algorithm 1): lock `i,j` for the first motion, then `k,l` for the second.

use crate::kinematics::LockedPair;
use std::fmt;

/// One of the six maneuver orders.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Order {
    /// The pair locked from the start to the via pose.
    pub first: LockedPair,
    /// The pair locked from the via pose to the goal.
    pub second: LockedPair,
}

impl Order {
    /// The six orders of SPEC §2, in that order: `[1,2,3,4] [1,3,2,4] [1,4,2,3] [2,3,1,4] [2,4,1,3] [3,4,1,2]`.
    pub const ALL: [Order; 6] = {
        let p = LockedPair::ALL;
        [
            Order { first: p[0], second: p[5] },
            Order { first: p[1], second: p[4] },
            Order { first: p[2], second: p[3] },
            Order { first: p[3], second: p[2] },
            Order { first: p[4], second: p[1] },
            Order { first: p[5], second: p[0] },
        ]
    };

    /// `[i, j, k, l]`, 1-based.
    pub fn one_based(&self) -> [usize; 4] {
        let [i, j] = self.first.one_based();
        let [k, l] = self.second.one_based();
        [i, j, k, l]
    }
}

impl fmt::Display for Order {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [i, j, k, l] = self.one_based();
        write!(f, "[{i},{j},{k},{l}]")
    }
}
