//! The query phase (paper §IV-B): connect start and goal to their nearest roadmap nodes — and to each other,
//! directly — with every valid maneuver, search the graph under the query's [`Objective`], then simplify the
//! route by shortcuts.
//!
//! Knows maneuvers, the roadmap and the objectives; nothing of files, the command line or the rig.

use super::objective::{DEFAULT_MIN_MARGIN, LegCost, Objective, SwitchTiming, Tally, headline};
use super::search::{Graph, Path, shortest, widest};
use super::simplify::{SimplifyOptions, SimplifyReport, simplify};
use super::{Roadmap, nearest, tree_of};
use crate::kinematics::{Pose, inverse_position};
use crate::maneuver::{Candidate, Configuration, ManeuverOptions, Order, best_via_pose, paper_cost};
use crate::model::RobotModel;
use rayon::prelude::*;

/// Query settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueryOptions {
    /// How many roadmap nodes the start and the goal are each tried against.
    pub neighbours: usize,
    /// How each maneuver is found and checked.
    pub maneuver: ManeuverOptions,
    /// What the route is chosen by.
    pub objective: Objective,
    /// The margin floor of [`Objective::Safe`].
    pub min_margin: f64,
    /// How long a lock step takes on the rig that will run the plan.
    pub timing: SwitchTiming,
    /// The shortcut pass after the graph search (its time budget).
    pub simplify: SimplifyOptions,
}

impl Default for QueryOptions {
    fn default() -> Self {
        Self {
            neighbours: 15,
            maneuver: ManeuverOptions::default(),
            objective: Objective::default(),
            min_margin: DEFAULT_MIN_MARGIN,
            timing: SwitchTiming::default(),
            simplify: SimplifyOptions::default(),
        }
    }
}

/// One maneuver of a route, in the direction it is driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteLeg {
    /// Where the maneuver starts.
    pub from: Pose,
    /// The two pairs locked in turn.
    pub order: Order,
    /// The via pose, where the locked pair is switched.
    pub via: Pose,
    /// Where the maneuver ends.
    pub to: Pose,
    /// The maneuver's cost as built (`1/n` by default).
    pub cost: f64,
    /// The paper's `1/n` at the via pose.
    pub paper_cost: f64,
    /// Smallest `inv_cond` along both motions.
    pub margin: f64,
    /// Both motions at the actuator speed limits, seconds.
    pub drive_time: f64,
}

/// The paper cost recorded where `1/n` is undefined (an RSSR singularity at the via pose).
pub const UNDEFINED_COST: f64 = 1e9;

impl RouteLeg {
    /// The maneuver of a valid candidate from `from` to `to`; `None` for an invalid one.
    pub fn of_candidate(
        model: &RobotModel,
        from: &Configuration,
        to: &Configuration,
        c: &Candidate,
    ) -> Option<Self> {
        let valid = c.valid()?;
        let via = valid.via;
        Some(Self {
            from: from.pose,
            order: c.order,
            via: via.pose,
            to: to.pose,
            cost: valid.cost,
            paper_cost: paper_cost(model, c.order, &via.pose).min(UNDEFINED_COST),
            margin: valid.min_margin,
            drive_time: model.drive_duration(&from.lengths, &via.lengths)
                + model.drive_duration(&via.lengths, &to.lengths),
        })
    }

    /// The same maneuver driven backwards: lock the second pair, drive to the via pose, lock the first.
    pub fn reversed(&self) -> Self {
        Self {
            from: self.to,
            order: Order { first: self.order.second, second: self.order.first },
            to: self.from,
            ..*self
        }
    }

    /// What the maneuver adds to a route's price.
    pub fn price(&self) -> LegCost {
        LegCost { order: self.order, cost: self.cost, margin: self.margin, drive_time: self.drive_time }
    }
}

/// A route from the start to the goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// The maneuvers, in the order driven.
    pub legs: Vec<RouteLeg>,
    /// The objective's headline value ([`headline`]: the paper's sum for `paper`, pair switches for
    /// `switches`, the duration otherwise).
    pub cost: f64,
    /// The objective the route was chosen by.
    pub objective: Objective,
    /// The margin floor the route was held to (`Safe`: `min_margin`, or the best achievable margin where no
    /// route keeps it; `Margin`: the best achievable margin).
    pub margin_floor: Option<f64>,
    /// False when `Safe` found no route above its floor and fell back to the widest margin.
    pub floor_met: bool,
    /// The lock-step timing the route was priced with.
    pub timing: SwitchTiming,
    /// What the shortcut pass did.
    pub simplification: SimplifyReport,
}

impl Route {
    /// The route's totals (maneuvers, lock steps, drive and switch time, margin, cost).
    pub fn tally(&self) -> Tally {
        Tally::of(&self.legs.iter().map(RouteLeg::price).collect::<Vec<_>>(), &self.timing)
    }

    /// The sum of the paper's `1/n` over the maneuvers.
    pub fn paper_cost(&self) -> f64 {
        self.legs.iter().map(|l| l.paper_cost).sum()
    }
}

/// Why a query found no route.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QueryError {
    /// The start or the goal violates a joint limit or collides.
    #[error("the {which} pose is out of reach: {reason}")]
    OutOfReach {
        /// `start` or `goal`.
        which: &'static str,
        /// The first violation.
        reason: String,
    },
    /// Neither a direct maneuver nor a chain through the roadmap joins them.
    #[error(
        "no path: the start connects to {start_links} and the goal to {goal_links} of their {tried} nearest \
         roadmap nodes (roadmap of {nodes} nodes, {edges} maneuvers), no direct maneuver joins them, and no \
         chain of maneuvers does"
    )]
    NoPath {
        /// Roadmap nodes the start has a valid maneuver to.
        start_links: usize,
        /// Roadmap nodes the goal has a valid maneuver to.
        goal_links: usize,
        /// Nearest nodes tried for each.
        tried: usize,
        /// Nodes in the roadmap.
        nodes: usize,
        /// Edges (valid maneuvers) in the roadmap.
        edges: usize,
    },
}

fn check(model: &RobotModel, pose: &Pose, which: &'static str) -> Result<Configuration, QueryError> {
    let ik = inverse_position(model, pose);
    match ik.violations.first() {
        Some(v) => Err(QueryError::OutOfReach { which, reason: v.to_string() }),
        None => Ok(Configuration::at(model, pose)),
    }
}

/// The roadmap's graph with the start (node n) and the goal (n + 1) connected, and every leg's poses.
struct Connected {
    graph: Graph,
    legs: Vec<RouteLeg>,
    start_links: usize,
    goal_links: usize,
    tried: usize,
}

fn connect(
    model: &RobotModel,
    roadmap: &Roadmap,
    (s, g): (&Configuration, &Configuration),
    opts: &QueryOptions,
) -> Connected {
    let n = roadmap.nodes.len();
    let mut graph = Graph::new(n + 2);
    let mut legs = Vec::with_capacity(roadmap.edges.len() + 12 * opts.neighbours + 6);
    for e in &roadmap.edges {
        let (from, to) = (roadmap.nodes[e.a].pose, roadmap.nodes[e.b].pose);
        let leg = RouteLeg {
            from,
            order: e.order,
            via: e.via,
            to,
            cost: e.cost,
            paper_cost: e.paper_cost,
            margin: e.margin,
            drive_time: e.drive_time,
        };
        graph.add(e.a, e.b, leg.price());
        legs.push(leg);
    }
    let poses: Vec<Pose> = roadmap.nodes.iter().map(|x| x.pose).collect();
    let length = model.characteristic_length();
    let tree = tree_of(&poses, length);
    let k = opts.neighbours.min(n);
    // Start → node and node → goal, and the direct start → goal maneuver, in parallel.
    let mut links: Vec<(usize, usize, Configuration, Configuration)> = Vec::new();
    for i in nearest(&tree, &s.pose, length, k) {
        links.push((n, i, *s, Configuration::at(model, &poses[i])));
    }
    for i in nearest(&tree, &g.pose, length, k) {
        links.push((i, n + 1, Configuration::at(model, &poses[i]), *g));
    }
    links.push((n, n + 1, *s, *g));
    let made: Vec<_> = links
        .par_iter()
        .map(|(a, b, ca, cb)| (*a, *b, ca, cb, best_via_pose(model, ca, cb, &opts.maneuver)))
        .collect();
    let (mut start_links, mut goal_links) = (0, 0);
    for (a, b, ca, cb, m) in made {
        if m.best.is_none() {
            continue;
        }
        start_links += usize::from(a == n && b != n + 1);
        goal_links += usize::from(b == n + 1 && a != n);
        for leg in m.candidates.iter().filter_map(|c| RouteLeg::of_candidate(model, ca, cb, c)) {
            graph.add(a, b, leg.price());
            legs.push(leg);
        }
    }
    Connected { graph, legs, start_links, goal_links, tried: k }
}

/// The search of the objective: the path, the margin floor it was held to, and whether that is the floor
/// asked for.
fn search(c: &Connected, ends: (usize, usize), opts: &QueryOptions) -> Option<(Path, Option<f64>, bool)> {
    let t = &opts.timing;
    match opts.objective {
        Objective::Paper | Objective::Time | Objective::Switches => {
            shortest(&c.graph, ends, opts.objective, f64::NEG_INFINITY, t).map(|p| (p, None, true))
        }
        Objective::Margin => {
            let best = widest(&c.graph, ends)?;
            shortest(&c.graph, ends, opts.objective, best, t).map(|p| (p, Some(best), true))
        }
        Objective::Safe => match shortest(&c.graph, ends, opts.objective, opts.min_margin, t) {
            Some(p) => Some((p, Some(opts.min_margin), true)),
            None => {
                let best = widest(&c.graph, ends)?;
                shortest(&c.graph, ends, opts.objective, best, t).map(|p| (p, Some(best), false))
            }
        },
    }
}

/// The best route from `start` to `goal` under `opts.objective`.
///
/// ```
/// use rbrps::kinematics::Pose;
/// use rbrps::model::RobotModel;
/// use rbrps::plan::Plan;
/// use rbrps::roadmap::{BuildOptions, Objective, QueryOptions, build, query};
/// let model = RobotModel::builtin();
/// let roadmap = build(&model, &BuildOptions { samples: 12, ..BuildOptions::paper(&model) }, &|_, _| {}).unwrap();
/// let goal = Pose::from_array([0.03, 0.025, 0.302, -0.02, 0.03, 0.04]);
/// let route = query(&model, &roadmap, &model.home, &goal, &QueryOptions::default()).unwrap();
/// let t = route.tally();
/// println!("{} maneuvers, {} switches, {:.1} s", t.maneuvers, t.pair_switches(), t.duration());
/// // The paper's objective on the same roadmap, and the plan file of either (SPEC §4).
/// let paper = QueryOptions { objective: Objective::Paper, ..QueryOptions::default() };
/// let route = query(&model, &roadmap, &model.home, &goal, &paper).unwrap();
/// let plan = Plan::from_route(&model, &model.home, &goal, &route);
/// assert_eq!(plan.summary.unwrap().objective, "paper");
/// ```
pub fn query(
    model: &RobotModel,
    roadmap: &Roadmap,
    start: &Pose,
    goal: &Pose,
    opts: &QueryOptions,
) -> Result<Route, QueryError> {
    let (s, g) = (check(model, start, "start")?, check(model, goal, "goal")?);
    let n = roadmap.nodes.len();
    let connected = connect(model, roadmap, (&s, &g), opts);
    let Some((path, margin_floor, floor_met)) = search(&connected, (n, n + 1), opts) else {
        return Err(QueryError::NoPath {
            start_links: connected.start_links,
            goal_links: connected.goal_links,
            tried: connected.tried,
            nodes: n,
            edges: roadmap.edges.len(),
        });
    };
    let legs: Vec<RouteLeg> = path
        .iter()
        .map(|&(k, forward)| if forward { connected.legs[k] } else { connected.legs[k].reversed() })
        .collect();
    let (legs, simplification) = if opts.objective == Objective::Paper {
        // The paper's planner: Dijkstra only.
        (legs, SimplifyReport::default())
    } else {
        simplify(model, legs, opts)
    };
    let mut route = Route {
        legs,
        cost: 0.0,
        objective: opts.objective,
        margin_floor,
        floor_met,
        timing: opts.timing,
        simplification,
    };
    route.cost = headline(opts.objective, &route.tally());
    Ok(route)
}
