//! Roadmap construction (Algorithm 2, paper §IV-A), in parallel and deterministic.
//!
//! Samples are drawn sequentially from one seeded generator; every neighbour pair is connected by
//! BestViaPose in parallel (rayon) and the results are gathered in pair order, so a seed gives the same
//! roadmap whatever the thread count. Where a direct connection fails, one intermediate configuration is
//! added: the midpoint of the two poses (translations averaged, rotation halfway along the geodesic); if the
//! midpoint is not admissible, up to three points drawn around it (from a generator seeded by the pair) are
//! tried instead. The pair counts as connected when both halves are. Each pair's edges are priced (paper cost,
//! drive time) on the worker thread that connected it, and only the valid maneuvers are kept from there on:
//! the gathering in pair order is appending.

use super::route::RouteLeg;
use super::sampling::{SamplingBox, admissible, draw_admissible};
use super::{Edge, Neighbours, Node, NodeKind, Roadmap, RoadmapGraph, Stats, neighbour_pairs};
use crate::kinematics::{Load, Pose};
use crate::maneuver::{
    Configuration, CostKind, Maneuver, ManeuverOptions, Status, ViaMethod, ViaSearch, best_via_pose,
};
use crate::model::RobotModel;
use petgraph::graph::NodeIndex;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use rayon::prelude::*;
use std::time::Instant;

/// Everything that decides a roadmap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildOptions {
    /// Random configurations drawn in the box (the paper: 100).
    pub samples: usize,
    /// Seed of the random draws: the same seed gives the same roadmap.
    pub seed: u64,
    /// Where the samples are drawn.
    pub region: SamplingBox,
    /// Which pairs of nodes are tried.
    pub neighbours: Neighbours,
    /// Samples with a smaller worst margin over the six pairs are redrawn.
    pub min_margin: f64,
    /// Whether a failed connection is retried through one intermediate configuration (Algorithm 2).
    pub intermediates: bool,
    /// How each maneuver is found and checked. Its path's `load` and `max_use` are not used: a roadmap is
    /// built for the robot's own weight within every rating, so that the uses its edges store are those of
    /// that load (a query with another load re-checks them).
    pub maneuver: ManeuverOptions,
}

impl BuildOptions {
    /// The paper's number of samples, the default of every front end.
    pub const PAPER_SAMPLES: usize = 100;
    /// The default seed of every front end.
    pub const DEFAULT_SEED: u64 = 1;

    /// The paper's roadmap, every front end's default: 100 samples, all pairs, intermediates, the default
    /// maneuver settings.
    pub fn paper(model: &RobotModel) -> Self {
        Self {
            samples: Self::PAPER_SAMPLES,
            seed: Self::DEFAULT_SEED,
            region: SamplingBox::paper(model),
            neighbours: Neighbours::default(),
            min_margin: 0.03,
            intermediates: true,
            maneuver: ManeuverOptions::default(),
        }
    }
}

impl BuildOptions {
    /// The `rbrps roadmap build` command line (without `--out`) that builds a roadmap with these options:
    /// only the options that differ from the defaults are named. The sampling box and the margin floor are
    /// the model's ([`BuildOptions::paper`]): no option sets them.
    pub fn command_line(&self) -> String {
        let mut c = format!("rbrps roadmap build --samples {} --seed {}", self.samples, self.seed);
        match self.neighbours {
            Neighbours::All => {}
            Neighbours::Nearest(k) => c += &format!(" --neighbours k={k}"),
            Neighbours::Radius(r) => c += &format!(" --neighbours r={r}"),
        }
        if !self.intermediates {
            c += " --no-intermediates";
        }
        let (m, d) = (&self.maneuver, ManeuverOptions::default());
        if m.via == ViaMethod::Paper {
            c += " --via paper";
        }
        if m.search == ViaSearch::Family {
            c += " --family";
        }
        if m.cost == CostKind::Path {
            c += " --cost path";
        }
        if m.path.singular_threshold != d.path.singular_threshold {
            c += &format!(" --singular-threshold {}", m.path.singular_threshold);
        }
        c
    }
}

/// Why a roadmap could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    #[error(
        "no admissible sample in {tries} draws: the sampling box is outside the workspace or too singular"
    )]
    /// Every draw was out of range, in collision or too close to a singularity.
    NoAdmissibleSample {
        /// Draws made.
        tries: usize,
    },
}

/// What one BestViaPose call gave the roadmap: its Table II counts and its valid maneuvers as edges (empty
/// when none is valid). Made on the worker threads, so that gathering is only appending.
struct Found {
    counts: Stats,
    edges: Vec<Edge>,
}

impl Found {
    fn of(model: &RobotModel, (from, to): (&Configuration, &Configuration), m: &Maneuver) -> Self {
        let mut counts = Stats::default();
        count(&mut counts, m);
        let legs = m.candidates.iter().filter_map(|c| RouteLeg::of_candidate(model, from, to, c));
        Self { counts, edges: legs.map(|l| edge(&l)).collect() }
    }

    fn connected(&self) -> bool {
        !self.edges.is_empty()
    }
}

/// What one neighbour pair produced.
enum Outcome {
    Direct(Found),
    /// The direct maneuver failed; the intermediate pose and the two halves (or none if no midpoint was
    /// admissible).
    Intermediate {
        direct: Found,
        mid: Option<Box<(Pose, Found, Found)>>,
    },
}

/// Adds the counts of one BestViaPose call (see [`count`]) to the statistics.
fn add(stats: &mut Stats, c: &Stats) {
    stats.evaluated_connections += c.evaluated_connections;
    stats.maneuvers_evaluated += c.maneuvers_evaluated;
    stats.maneuvers_discarded += c.maneuvers_discarded;
    stats.discarded_joint_limits += c.discarded_joint_limits;
    stats.discarded_no_convergence += c.discarded_no_convergence;
    stats.discarded_collision += c.discarded_collision;
    stats.discarded_overload += c.discarded_overload;
    stats.discarded_other += c.discarded_other;
}

/// Counts one BestViaPose call in the statistics.
fn count(stats: &mut Stats, m: &Maneuver) {
    stats.evaluated_connections += 1;
    stats.maneuvers_evaluated += m.candidates.len();
    for c in &m.candidates {
        match c.status() {
            Status::Valid => continue,
            Status::JointLimits => stats.discarded_joint_limits += 1,
            Status::NoConvergence => stats.discarded_no_convergence += 1,
            Status::Collision => stats.discarded_collision += 1,
            Status::Overload => stats.discarded_overload += 1,
            Status::BranchJump | Status::Singular => stats.discarded_other += 1,
        }
        stats.maneuvers_discarded += 1;
    }
}

fn midpoint(a: &Pose, b: &Pose) -> Pose {
    let half = (a.rotation.inverse() * b.rotation).powf(0.5);
    Pose { translation: 0.5 * (a.translation + b.translation), rotation: a.rotation * half }
}

/// The intermediate configuration for a failed pair (see the module doc).
fn intermediate(model: &RobotModel, a: &Pose, b: &Pose, opts: &BuildOptions, pair_seed: u64) -> Option<Pose> {
    let mid = midpoint(a, b);
    if admissible(model, &mid, opts.min_margin) {
        return Some(mid);
    }
    let mut rng = StdRng::seed_from_u64(pair_seed);
    let spread = opts.region.half_width.map(|h| 0.25 * h);
    (0..3).find_map(|_| {
        let m = mid.to_array();
        let p = Pose::from_array(std::array::from_fn(|k| m[k] + spread[k] * rng.random_range(-1.0..=1.0)));
        admissible(model, &p, opts.min_margin).then_some(p)
    })
}

fn connect(
    model: &RobotModel,
    nodes: &[Configuration],
    (i, j): (usize, usize),
    opts: &BuildOptions,
) -> Outcome {
    let direct = best_via_pose(model, &nodes[i], &nodes[j], &opts.maneuver);
    let direct = Found::of(model, (&nodes[i], &nodes[j]), &direct);
    if direct.connected() || !opts.intermediates {
        return Outcome::Direct(direct);
    }
    let seed = opts.seed ^ ((i as u64) << 32 | j as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let mid = intermediate(model, &nodes[i].pose, &nodes[j].pose, opts, seed).map(|p| {
        let c = Configuration::at(model, &p);
        let first = best_via_pose(model, &nodes[i], &c, &opts.maneuver);
        let second = best_via_pose(model, &c, &nodes[j], &opts.maneuver);
        (p, Found::of(model, (&nodes[i], &c), &first), Found::of(model, (&c, &nodes[j]), &second))
    });
    Outcome::Intermediate { direct, mid: mid.map(Box::new) }
}

/// Every valid candidate of a connection from `a` to `b`, in the order of the six orders.
fn edges_of((a, b): (usize, usize), found: &Found, out: &mut RoadmapGraph) {
    let (a, b) = (NodeIndex::new(a), NodeIndex::new(b));
    for e in &found.edges {
        out.add_edge(a, b, *e);
    }
}

fn edge(l: &RouteLeg) -> Edge {
    Edge {
        order: l.order,
        via: Edge::via_of(&l.via),
        cost: l.cost,
        paper_cost: l.paper_cost,
        margin: l.margin,
        drive_time: l.drive_time,
        force_use: l.force_use,
        brake_use: l.brake_use,
    }
}

/// Where a build's time went, seconds (wall clock).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BuildPhases {
    /// Drawing the admissible samples.
    pub sampling: f64,
    /// Choosing the neighbour pairs.
    pub neighbours: f64,
    /// Connecting the pairs (BestViaPose, intermediates): the parallel part.
    pub connecting: f64,
    /// Gathering the outcomes into the graph (the edges' prices, Table II).
    pub gathering: f64,
}

/// Builds the roadmap; `progress(done, total)` is called as neighbour pairs finish (from worker threads).
///
/// ```
/// use rbrps::model::RobotModel;
/// use rbrps::roadmap::{BuildOptions, build};
/// let model = RobotModel::builtin();
/// let opts = BuildOptions { samples: 12, ..BuildOptions::paper(&model) };
/// let roadmap = build(&model, &opts, &|_done, _total| {}).unwrap();
/// let s = roadmap.stats;
/// assert_eq!(s.possible_direct_connections, 12 * 11 / 2);
/// assert!(s.established_connections > 0 && roadmap.edge_count() > 0);
/// ```
pub fn build(
    model: &RobotModel,
    opts: &BuildOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Roadmap, BuildError> {
    build_timed(model, opts, progress).map(|(r, _)| r)
}

/// [`build`], with where its time went.
pub fn build_timed(
    model: &RobotModel,
    opts: &BuildOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(Roadmap, BuildPhases), BuildError> {
    let mut opts = *opts;
    opts.maneuver.path.load = Load::default();
    opts.maneuver.path.max_use = 1.0;
    let opts = &opts;
    let mut phases = BuildPhases::default();
    let mut clock = Instant::now();
    let mut lap = |to: &mut f64| {
        *to = clock.elapsed().as_secs_f64();
        clock = Instant::now();
    };
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let mut stats = Stats { random_configurations: opts.samples, ..Stats::default() };
    let mut poses = Vec::with_capacity(opts.samples);
    for _ in 0..opts.samples {
        let tries = 10_000;
        let (p, redrawn) = draw_admissible(model, &opts.region, opts.min_margin, &mut rng, tries)
            .ok_or(BuildError::NoAdmissibleSample { tries })?;
        stats.redrawn_samples += redrawn;
        poses.push(p);
    }
    let configs: Vec<Configuration> = poses.iter().map(|p| Configuration::at(model, p)).collect();
    lap(&mut phases.sampling);
    let pairs = neighbour_pairs(&poses, model.characteristic_length(), opts.neighbours);
    stats.possible_direct_connections = pairs.len();
    lap(&mut phases.neighbours);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let outcomes: Vec<Outcome> = pairs
        .par_iter()
        .map(|&pair| {
            let o = connect(model, &configs, pair, opts);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, pairs.len());
            o
        })
        .collect();
    lap(&mut phases.connecting);
    let mut graph = RoadmapGraph::with_capacity(poses.len(), 6 * pairs.len());
    for p in &poses {
        graph.add_node(Node { pose: *p, kind: NodeKind::Sample });
    }
    for (&(i, j), outcome) in pairs.iter().zip(&outcomes) {
        match outcome {
            Outcome::Direct(m) => {
                add(&mut stats, &m.counts);
                if m.connected() {
                    edges_of((i, j), m, &mut graph);
                    stats.established_connections += 1;
                } else {
                    stats.failed_direct_connections += 1;
                }
            }
            Outcome::Intermediate { direct, mid } => {
                add(&mut stats, &direct.counts);
                stats.failed_direct_connections += 1;
                let Some((p, m1, m2)) = mid.as_deref() else {
                    stats.failed_after_intermediate += 1;
                    continue;
                };
                add(&mut stats, &m1.counts);
                add(&mut stats, &m2.counts);
                if m1.connected() && m2.connected() {
                    let k = graph.add_node(Node { pose: *p, kind: NodeKind::Intermediate }).index();
                    stats.intermediate_configurations += 1;
                    edges_of((i, k), m1, &mut graph);
                    edges_of((k, j), m2, &mut graph);
                    stats.established_connections += 2;
                } else {
                    stats.failed_after_intermediate += 1;
                }
            }
        }
    }
    lap(&mut phases.gathering);
    Ok((Roadmap { model_hash: model.hash(), options: *opts, graph, stats }, phases))
}
