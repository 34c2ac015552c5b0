//! The probabilistic roadmap (paper §IV): configurations sampled around home, connected by the valid
//! maneuvers between neighbours (Algorithm 2), queried by a graph search under an [`Objective`] chosen per
//! query (the paper's Dijkstra by maneuver cost, or duration, switches, margin), then simplified.
//!
//! This module knows maneuvers and kinematics; it knows nothing of the command line, of files on disk
//! (`file` only turns a roadmap into text and back) or of the rig.

mod build;
mod file;
mod neighbours;
mod objective;
mod query;
mod sampling;
mod search;
mod simplify;

pub use build::{BuildError, BuildOptions, build};
pub use file::{FORMAT, RoadmapFileError, from_json, to_json};
pub use neighbours::{Neighbours, coordinates, distance, nearest, neighbour_pairs, tree_of};
pub use objective::{DEFAULT_MIN_MARGIN, Key, LegCost, Objective, SwitchTiming, Tally, headline, key};
pub use query::{QueryError, QueryOptions, Route, RouteLeg, query};
pub use sampling::{SamplingBox, admissible, draw_admissible, worst_margin};
pub use simplify::{SimplifyOptions, SimplifyReport};

use crate::kinematics::Pose;
use crate::maneuver::Order;

/// Where a node came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    Sample,
    Intermediate,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    pub pose: Pose,
    pub kind: NodeKind,
}

/// One valid maneuver from node `a` to node `b` (drive it backwards to go from `b` to `a`). A connection
/// between two nodes keeps every valid order as an edge, so the objective is chosen at query time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    pub a: usize,
    pub b: usize,
    pub order: Order,
    pub via: Pose,
    /// The maneuver's cost as built (`ManeuverOptions::cost`: the paper's `1/n` by default).
    pub cost: f64,
    /// The paper's cost, `1/n` at the via pose (the worse of the two pairs), whatever the build's cost.
    pub paper_cost: f64,
    /// Smallest `inv_cond` along both motions.
    pub margin: f64,
    /// Both motions at the actuator speed limits (slowest leg), seconds.
    pub drive_time: f64,
}

impl Edge {
    /// Pair switches inside the maneuver (from its first pair to its second).
    pub const SWITCHES: usize = 1;
}

/// Table II of the paper (SPEC §3 `stats`), plus how many samples were redrawn. Each discarded maneuver
/// counts under exactly one reason, so the reasons add up to `maneuvers_discarded`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    pub random_configurations: usize,
    pub intermediate_configurations: usize,
    pub evaluated_connections: usize,
    pub possible_direct_connections: usize,
    pub failed_direct_connections: usize,
    pub failed_after_intermediate: usize,
    pub established_connections: usize,
    pub maneuvers_evaluated: usize,
    pub maneuvers_discarded: usize,
    pub discarded_joint_limits: usize,
    pub discarded_no_convergence: usize,
    pub discarded_collision: usize,
    /// Branch jumps and singular paths.
    pub discarded_other: usize,
    /// Samples redrawn because they were out of range, in collision or near-singular.
    pub redrawn_samples: usize,
}

/// A built roadmap.
#[derive(Debug, Clone, PartialEq)]
pub struct Roadmap {
    /// [`RobotModel::hash`](crate::model::RobotModel::hash) of the robot it was built for.
    pub model_hash: String,
    pub options: BuildOptions,
    pub nodes: Vec<Node>,
    /// Every valid maneuver of every established connection (up to six per connection, sorted by
    /// connection and order); `stats.established_connections` counts the connections.
    pub edges: Vec<Edge>,
    pub stats: Stats,
}
