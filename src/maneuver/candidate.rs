//! One candidate maneuver (an order of Algorithm 1) and what came of it: valid with its via pose, cost and
//! margin, or failed with its status — and which part of the via family was searched to decide.

use super::{Order, Status};
use crate::kinematics::{LegPeaks, Pose, inverse_position};
use crate::model::RobotModel;

/// A configuration of SPEC §1: a pose with its lengths and phi.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Configuration {
    /// The platform pose.
    pub pose: Pose,
    /// The four leg lengths, metres.
    pub lengths: [f64; 4],
    /// The four legs' plane angles `phi`, radians.
    pub phi: [f64; 4],
}

impl Configuration {
    /// The configuration at `pose`: its lengths and phi by inverse kinematics (limits not checked).
    pub fn at(model: &RobotModel, pose: &Pose) -> Self {
        let ik = inverse_position(model, pose);
        Self { pose: *pose, lengths: ik.lengths(), phi: ik.phi() }
    }
}

/// A valid maneuver: both motions through `via` pass ValidPath.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Valid {
    /// The via pose, where the locked pair is switched.
    pub via: Configuration,
    /// The price ([`super::CostKind`]); finite.
    pub cost: f64,
    /// The paper's `1/n` at the via pose (eq. 25, the worse of the two locked pairs; infinite where `n` is
    /// undefined): the price itself with the paper's cost, computed once.
    pub paper_cost: f64,
    /// Smallest margin (inverse condition number of the line matrix) along both motions.
    pub min_margin: f64,
    /// Tracking steps of both motions.
    pub steps: usize,
    /// The largest actuator forces and brake torques along both motions, under the path's load.
    pub peaks: LegPeaks,
}

/// What a candidate came to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Both motions passed ValidPath.
    Valid(Valid),
    /// Rejected with `status` (never [`Status::Valid`]). `via` is the via pose whose path failed first, or,
    /// when no searched via pose was within the limits, the first one found; `None` when none was found.
    Failed {
        /// Why it was rejected.
        status: Status,
        /// The via pose that failed (see above).
        via: Option<Configuration>,
    },
}

/// How the heights (z) of the via poses were searched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Heights {
    /// Only the height the solver ended at (the start's: the via equations do not move z).
    Solver,
    /// These offsets from each solution's height.
    Offsets(&'static [f64]),
    /// Every height: the heights within stroke, theta and cone are exact intervals at each family point.
    All,
}

/// Which part of the via family a candidate searched (the JSON's `search`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Searched {
    /// Seeds of the via-pose solver (1: the start alone; the robust solver adds six tilted ones on failure).
    pub seeds: usize,
    /// Points of the family examined (a point: a via pose up to its height).
    pub points: usize,
    /// Which heights were searched at each point.
    pub heights: Heights,
    /// Largest arc length followed along the family's curve from the first via pose or its mirror (scaled
    /// metres: rotations count times the platform radius); 0 when the curve was not followed.
    pub arc: f64,
    /// Whether the mirrored branch (tilted the other way) was searched too.
    pub mirror: bool,
    /// Points found within every limit at the via pose (at some height).
    pub within_limits: usize,
    /// Paths checked (ValidPath runs).
    pub paths: usize,
}

impl Searched {
    /// What the first via pose alone searches.
    pub fn first(seeds: usize, found: bool) -> Self {
        let points = usize::from(found);
        Self { seeds, points, heights: Heights::Solver, arc: 0.0, mirror: false, within_limits: 0, paths: 0 }
    }
}

/// One candidate maneuver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The two pairs locked in turn.
    pub order: Order,
    /// Valid (with via pose, cost and margin) or failed (with its status).
    pub outcome: Outcome,
    /// How much of the via family was searched.
    pub search: Searched,
}

impl Candidate {
    /// `Valid`, or why the candidate failed.
    pub fn status(&self) -> Status {
        match self.outcome {
            Outcome::Valid(_) => Status::Valid,
            Outcome::Failed { status, .. } => status,
        }
    }

    /// The maneuver, when valid.
    pub fn valid(&self) -> Option<&Valid> {
        match &self.outcome {
            Outcome::Valid(v) => Some(v),
            Outcome::Failed { .. } => None,
        }
    }

    /// The via pose: the valid one, or the one the failure refers to.
    pub fn via(&self) -> Option<&Configuration> {
        match &self.outcome {
            Outcome::Valid(v) => Some(&v.via),
            Outcome::Failed { via, .. } => via.as_ref(),
        }
    }
}
