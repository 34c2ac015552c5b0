//! The probabilistic roadmap (paper §IV): configurations sampled around home, connected by the valid
//! maneuvers between neighbours (Algorithm 2), queried by a graph search under an [`Objective`] chosen per
//! query (the paper's Dijkstra by maneuver cost, or duration, switches, margin), then simplified.
//!
//! The roadmap's graph is a petgraph [`UnGraph`]: nodes are configurations, edges maneuvers (each stored in
//! the direction it was found, `source → target`, and driven either way). The query searches the product of
//! that graph with the locked pair (module `search`, petgraph's `astar`).
//!
//! This module knows maneuvers and kinematics; it knows nothing of the command line, of files on disk
//! (`file` only turns a roadmap into bytes and back, `export` into other tools' text) or of the rig.

mod build;
mod export;
mod file;
mod limits;
mod neighbours;
mod objective;
mod query;
mod recheck;
mod route;
mod sampling;
mod search;
mod simplify;

pub use build::{BuildError, BuildOptions, BuildPhases, build, build_timed};
pub use export::{ExportFormat, export, to_dot, to_graphml, to_node_link_json};
pub use file::{FORMAT, MAGIC, RoadmapFileError, build_key, from_bytes, options_of, to_bytes};
pub use limits::{MAX_SAMPLES, MAX_SAMPLES_ALL_PAIRS, MAX_SIMPLIFY_MS, MAX_TRIED, OptionsError, check_size};
pub use neighbours::{
    MAX_NEAREST, Neighbours, ParseNeighboursError, coordinates, distance, nearest, neighbour_pairs, tree_of,
};
pub use objective::{
    DEFAULT_MIN_MARGIN, Key, LegCost, Objective, Pricing, SwitchTiming, Tally, headline, key,
};
pub use query::{QueryError, QueryOptions, query};
pub use route::{Route, RouteLeg, SimplifyReport, UNDEFINED_COST};
pub use sampling::{SamplingBox, admissible, draw_admissible, worst_margin};
pub use simplify::SimplifyOptions;

use crate::kinematics::Pose;
use crate::maneuver::Order;
use petgraph::graph::{NodeIndex, UnGraph};

/// Where a node came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    /// A random configuration drawn in the sampling box.
    Sample,
    /// A configuration added between two samples whose direct connection failed.
    Intermediate,
}

#[derive(Debug, Clone, Copy, PartialEq)]
/// A roadmap node: a configuration of the platform, given by its pose.
pub struct Node {
    /// The platform pose.
    pub pose: Pose,
    /// Where it came from.
    pub kind: NodeKind,
}

/// One valid maneuver from its graph edge's source node to its target (drive it backwards to go the other
/// way). A connection between two nodes keeps every valid order as an edge, so the objective is chosen at
/// query time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// The two pairs locked in turn, driving from the source node to the target.
    pub order: Order,
    /// The via pose `[x, y, z, roll, pitch, yaw]` (SPEC §1 angles) in single precision, as the file keeps
    /// it: for display and export only, since a query finds every maneuver it uses again from the robot,
    /// exact via pose included (module `recheck`). Four times smaller than a [`Pose`], and no rotation to
    /// make for each of a large roadmap's edges as it loads.
    pub via: [f32; 6],
    /// The maneuver's cost as built (`ManeuverOptions::cost`: the paper's `1/n` by default).
    pub cost: f64,
    /// The paper's cost, `1/n` at the via pose (the worse of the two pairs), whatever the build's cost.
    pub paper_cost: f64,
    /// Smallest `inv_cond` along both motions.
    pub margin: f64,
    /// Both motions at the actuator speed limits (slowest leg), seconds.
    pub drive_time: f64,
    /// The largest use of an actuator's force rating along both motions, for the robot's own weight (0 when
    /// no actuator is rated).
    pub force_use: f64,
    /// The largest use of a locked brake's holding torque along both motions, for the robot's own weight (0
    /// when no brake is rated).
    pub brake_use: f64,
}

impl Edge {
    /// Pair switches inside the maneuver (from its first pair to its second).
    pub const SWITCHES: usize = 1;

    /// `via` as it is kept: each number rounded to single precision.
    pub fn via_of(pose: &Pose) -> [f32; 6] {
        pose.to_array().map(|v| v as f32)
    }
}

/// Table II of the paper (SPEC §3 `stats`), plus how many samples were redrawn. Each discarded maneuver
/// counts under exactly one reason, so the reasons add up to `maneuvers_discarded`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    /// Samples drawn (Table II: "Number of random configurations").
    pub random_configurations: usize,
    /// Intermediate configurations added.
    pub intermediate_configurations: usize,
    /// Connections evaluated, direct and through intermediates.
    pub evaluated_connections: usize,
    /// Pairs of samples tried directly (with `Neighbours::All` every pair: `n(n − 1)/2`).
    pub possible_direct_connections: usize,
    /// Direct connections with no valid maneuver.
    pub failed_direct_connections: usize,
    /// Of those, the ones that still failed through one intermediate configuration.
    pub failed_after_intermediate: usize,
    /// Connections with at least one valid maneuver.
    pub established_connections: usize,
    /// Candidate maneuvers checked (six per evaluated connection).
    pub maneuvers_evaluated: usize,
    /// Candidates rejected, for any reason.
    pub maneuvers_discarded: usize,
    /// Rejected for leaving a joint range or the stroke.
    pub discarded_joint_limits: usize,
    /// Rejected because the via pose or the tracking did not converge.
    pub discarded_no_convergence: usize,
    /// Rejected for a collision between legs.
    pub discarded_collision: usize,
    /// Rejected for an actuator force or a brake torque beyond its rating (the robot's own weight).
    pub discarded_overload: usize,
    /// Branch jumps and singular paths.
    pub discarded_other: usize,
    /// Samples redrawn because they were out of range, in collision or near-singular.
    pub redrawn_samples: usize,
}

impl Stats {
    /// Table II of the paper: each row's name and count, in the paper's order (with the reasons for discarding
    /// a maneuver and the redrawn samples after it).
    pub fn rows(&self) -> [(&'static str, usize); 15] {
        [
            ("Number of random configurations", self.random_configurations),
            ("Intermediate configurations added", self.intermediate_configurations),
            ("Evaluated connections", self.evaluated_connections),
            ("Possible direct connections", self.possible_direct_connections),
            ("Failed direct connections", self.failed_direct_connections),
            ("Failed after adding one intermediate configuration", self.failed_after_intermediate),
            ("Established connections", self.established_connections),
            ("Maneuvers evaluated (6 per connection)", self.maneuvers_evaluated),
            ("Maneuvers discarded", self.maneuvers_discarded),
            ("  outside joint limits", self.discarded_joint_limits),
            ("  no convergence", self.discarded_no_convergence),
            ("  collisions", self.discarded_collision),
            ("  overload (beyond a rating)", self.discarded_overload),
            ("  other (branch jump, singular)", self.discarded_other),
            ("Samples redrawn (out of range, colliding, near-singular)", self.redrawn_samples),
        ]
    }
}

impl std::fmt::Display for Stats {
    /// Table II as text, one row a line: the name, then the count.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (name, v) in self.rows() {
            writeln!(f, "{name:<58} {v:>9}")?;
        }
        Ok(())
    }
}

/// The roadmap's graph: configurations joined by maneuvers.
pub type RoadmapGraph = UnGraph<Node, Edge>;

/// A built roadmap.
#[derive(Debug, Clone)]
pub struct Roadmap {
    /// [`RobotModel::hash`](crate::model::RobotModel::hash) of the robot it was built for.
    pub model_hash: String,
    /// What it was built with.
    pub options: BuildOptions,
    /// The nodes (the samples, then the intermediates) and every valid maneuver of every established
    /// connection (up to six per connection, added by connection and order; `stats.established_connections`
    /// counts the connections).
    pub graph: RoadmapGraph,
    /// Its Table II.
    pub stats: Stats,
}

impl Roadmap {
    /// How many nodes.
    pub fn node_count(&self) -> usize {
        self.graph.node_count()
    }

    /// How many edges (maneuvers).
    pub fn edge_count(&self) -> usize {
        self.graph.edge_count()
    }

    /// Node `i`.
    pub fn node(&self, i: usize) -> &Node {
        &self.graph[NodeIndex::new(i)]
    }

    /// The nodes, in index order.
    pub fn nodes(&self) -> impl ExactSizeIterator<Item = &Node> + Clone {
        self.graph.raw_nodes().iter().map(|n| &n.weight)
    }

    /// The edges in the order they were added: the node each starts at, the node it ends at, the maneuver.
    pub fn edges(&self) -> impl ExactSizeIterator<Item = (usize, usize, &Edge)> + Clone {
        self.graph.raw_edges().iter().map(|e| (e.source().index(), e.target().index(), &e.weight))
    }
}

impl PartialEq for Roadmap {
    /// The same robot, options, Table II, nodes and edges (in the same order).
    fn eq(&self, other: &Self) -> bool {
        (&self.model_hash, &self.options, &self.stats) == (&other.model_hash, &other.options, &other.stats)
            && self.nodes().eq(other.nodes())
            && self.edges().eq(other.edges())
    }
}
