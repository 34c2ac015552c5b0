//! What the kinematics answers, as plain data — arrays, legs and pairs numbered from 1, violations as text —
//! that serialises to the JSON of `rbrps ik`, `fk` and `singularity --json` and to the dicts of the Python
//! package: one report per question, the same for every front end, so that they cannot drift apart.
//!
//! Also the checks of what a user gives these questions (lengths, a reachable pose) that every front end
//! shares. Knows the kinematics and serde; nothing of the command line or Python.

use super::{
    Closure, LockedPair, NewtonOptions, Pose, Violation, assembly_modes, inverse_position, leg_states,
    singularity,
};
use crate::model::{LEGS, RobotModel};
use crate::text::list;
use serde::Serialize;
use std::fmt;

/// `rbrps ik --json`: the inverse position analysis at a pose (paper §II-A).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IkReport {
    /// The pose, `[x, y, z, roll, pitch, yaw]`.
    pub pose: [f64; 6],
    /// The four leg lengths, metres.
    pub lengths: [f64; LEGS],
    /// The four plane angles `phi`, radians.
    pub phi: [f64; LEGS],
    /// The four swing angles `theta`, radians.
    pub theta: [f64; LEGS],
    /// The four tip points `P_i` (the spherical-joint centres), world frame.
    pub points: [[f64; 3]; LEGS],
    /// Whether the pose breaks no joint range and no legs collide.
    pub within_limits: bool,
    /// Every limit the pose breaks, one line each.
    pub violations: Vec<String>,
}

impl IkReport {
    /// The report at `pose`.
    pub fn at(model: &RobotModel, pose: &Pose) -> Self {
        let ik = inverse_position(model, pose);
        Self {
            pose: pose.to_array(),
            lengths: ik.lengths(),
            phi: ik.phi(),
            theta: ik.legs.map(|l| l.theta),
            points: ik.legs.map(|l| l.point.into()),
            within_limits: ik.within_limits(),
            violations: lines(&ik.violations),
        }
    }
}

/// One platform pose of `rbrps fk`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FkPose {
    /// The pose.
    pub pose: [f64; 6],
    /// Every leg's `phi` there (the locked legs' exactly as given).
    pub phi: [f64; LEGS],
}

/// `rbrps fk --json`: the platform poses of one closure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FkReport {
    /// The locked pair, 1-based, lower leg first.
    pub locked: [usize; 2],
    /// Every assembly mode, or the one solution reached from the seed.
    pub solutions: Vec<FkPose>,
    /// `solutions.len()`.
    pub count: usize,
}

impl FkReport {
    /// Every assembly mode of `closure`, or with `near` only the solution Newton's method reaches from it
    /// (the tracker; none where it does not converge).
    pub fn solve(model: &RobotModel, closure: &Closure, near: Option<&Pose>) -> Self {
        let poses: Vec<Pose> = match near {
            Some(seed) => closure
                .solve_near(model, seed, &NewtonOptions::default())
                .map(|s| s.pose)
                .into_iter()
                .collect(),
            None => assembly_modes(model, closure).into_iter().map(|m| m.pose).collect(),
        };
        let solutions: Vec<FkPose> = poses
            .iter()
            .map(|p| {
                let mut phi = leg_states(model, p).map(|l| l.phi);
                for (s, k) in closure.pair.locked().into_iter().enumerate() {
                    phi[k] = closure.phi[s];
                }
                FkPose { pose: p.to_array(), phi }
            })
            .collect();
        Self { locked: closure.pair.one_based(), count: solutions.len(), solutions }
    }
}

/// `rbrps singularity --json`: the measures of SPEC §2 at a pose with a pair locked.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SingularityReport {
    /// The pose.
    pub pose: [f64; 6],
    /// The locked pair, 1-based.
    pub locked: [usize; 2],
    /// Paper eq. (24); `None` where eq. (21) is undefined.
    pub k1: Option<f64>,
    /// Paper eq. (24); `None` where eq. (21) is undefined.
    pub k2: Option<f64>,
    /// Paper eq. (25); `None` where undefined or infinite.
    pub n: Option<f64>,
    /// `u3`, `u2`, `h2` coplanar: eq. (21) undefined (an RSSR-loop singularity).
    pub rssr_singular: bool,
    /// Determinant of the line matrix, m³.
    pub line_det: f64,
    /// σ_min/σ_max of the normalised line matrix: the measure the planner uses.
    pub inv_cond: f64,
    /// Whether the pose is within every joint range (the measures are geometry either way).
    pub within_limits: bool,
    /// Every limit the pose breaks, one line each.
    pub violations: Vec<String>,
}

impl SingularityReport {
    /// The measures at `pose` with `pair` locked (also where the pose is out of reach: described, not
    /// refused).
    pub fn at(model: &RobotModel, pose: &Pose, pair: LockedPair) -> Self {
        let s = singularity(model, pose, pair);
        let violations = lines(&inverse_position(model, pose).violations);
        Self {
            pose: pose.to_array(),
            locked: pair.one_based(),
            k1: s.paper.map(|p| p.k1),
            k2: s.paper.map(|p| p.k2),
            n: s.finite_n(),
            rssr_singular: s.rssr_singular,
            line_det: s.line_det,
            inv_cond: s.inv_cond,
            within_limits: violations.is_empty(),
            violations,
        }
    }
}

fn lines(violations: &[Violation]) -> Vec<String> {
    violations.iter().map(Violation::to_string).collect()
}

/// Why what a user gave is not a closure or a reachable pose.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// A leg length is zero, negative or not finite.
    #[error("value {leg} must be a positive length")]
    NotPositive {
        /// The leg, from 1.
        leg: usize,
    },
    /// The pose breaks a joint range or makes legs collide.
    #[error("the pose is out of reach ({0})")]
    OutOfReach(Violation),
}

impl Closure {
    /// The closure of `lengths` (each positive) with `pair` locked, its legs' `phi` given in the order a user
    /// wrote the pair: `first_written` is the leg (from 1) written first, so `4,1` takes `phi_4, phi_1`.
    pub fn as_written(
        pair: LockedPair,
        first_written: usize,
        phi: [f64; 2],
        lengths: [f64; LEGS],
    ) -> Result<Self, InputError> {
        if let Some(k) = lengths.iter().position(|d| !(*d > 0.0 && d.is_finite())) {
            return Err(InputError::NotPositive { leg: k + 1 });
        }
        let phi = if first_written == pair.one_based()[0] { phi } else { [phi[1], phi[0]] };
        Ok(Self { pair, phi, lengths })
    }
}

/// A pose that must be reachable (a maneuver's or a plan's start and goal): within every joint range and
/// collision-free, else the first limit it breaks.
pub fn reachable(model: &RobotModel, pose: &Pose) -> Result<(), InputError> {
    match inverse_position(model, pose).violations.first() {
        Some(v) => Err(InputError::OutOfReach(*v)),
        None => Ok(()),
    }
}

impl fmt::Display for IkReport {
    /// The text of `rbrps ik`: per leg its length, `phi`, `theta` and tip point, then the limits broken.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "pose: {}", list(&self.pose, 4))?;
        writeln!(f, "{:<5} {:>10} {:>9} {:>9} {:>28}", "leg", "length m", "phi", "theta", "tip point P (m)")?;
        for k in 0..LEGS {
            writeln!(
                f,
                "leg{:<2} {:>10.5} {:>9.4} {:>9.4} {:>28}",
                k + 1,
                self.lengths[k],
                self.phi[k],
                self.theta[k],
                list(&self.points[k], 5)
            )?;
        }
        if self.within_limits {
            return writeln!(f, "within limits");
        }
        self.violations.iter().try_for_each(|v| writeln!(f, "violation: {v}"))
    }
}

impl fmt::Display for FkReport {
    /// The text of `rbrps fk`: the solutions' poses.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "locked pair {},{}: {} solution(s)", self.locked[0], self.locked[1], self.count)?;
        for (n, sol) in self.solutions.iter().enumerate() {
            writeln!(f, "{:>3}: pose {}", n + 1, list(&sol.pose, 6))?;
        }
        Ok(())
    }
}

impl fmt::Display for SingularityReport {
    /// The text of `rbrps singularity`: k1, k2, n, the line matrix's determinant and margin.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let opt = |v: Option<f64>| v.map_or("undefined".to_string(), |v| format!("{v:.6}"));
        writeln!(f, "locked pair {},{}", self.locked[0], self.locked[1])?;
        writeln!(f, "k1 {}  k2 {}  n {}", opt(self.k1), opt(self.k2), opt(self.n))?;
        if self.rssr_singular {
            writeln!(f, "u3, u2, h2 are coplanar: eq. (21) is undefined (RSSR-loop singularity)")?;
        }
        writeln!(
            f,
            "line-matrix determinant {:.6e} m^3, inverse condition number {:.6}",
            self.line_det, self.inv_cond
        )?;
        match self.violations.first() {
            Some(v) => writeln!(
                f,
                "note: the robot cannot reach this pose ({v}); the measures describe its geometry"
            ),
            None => Ok(()),
        }
    }
}
