//! The query phase (paper §IV-B): connect start and goal to their neighbours in the roadmap with the best
//! maneuvers, then Dijkstra (petgraph's A* with a zero heuristic, to get the path) by maneuver cost.

use super::{Roadmap, nearest, tree_of};
use crate::kinematics::{Pose, inverse_position};
use crate::maneuver::{Configuration, ManeuverOptions, Order, best_via_pose};
use crate::model::RobotModel;
use petgraph::graph::{NodeIndex, UnGraph};
use rayon::prelude::*;

/// Query settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueryOptions {
    /// How many roadmap nodes the start and the goal are each tried against.
    pub neighbours: usize,
    pub maneuver: ManeuverOptions,
}

impl Default for QueryOptions {
    fn default() -> Self {
        Self { neighbours: 15, maneuver: ManeuverOptions::default() }
    }
}

/// One maneuver of a route, in the direction it is driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteLeg {
    pub from: Pose,
    pub order: Order,
    pub via: Pose,
    pub to: Pose,
    pub cost: f64,
}

impl RouteLeg {
    /// The same maneuver driven backwards: lock the second pair, drive to the via pose, lock the first.
    pub fn reversed(&self) -> Self {
        Self {
            from: self.to,
            order: Order { first: self.order.second, second: self.order.first },
            via: self.via,
            to: self.from,
            cost: self.cost,
        }
    }
}

/// A path through the roadmap.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    pub legs: Vec<RouteLeg>,
    pub cost: f64,
}

/// Why a query found no route.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QueryError {
    #[error("the {which} pose is out of reach: {reason}")]
    OutOfReach { which: &'static str, reason: String },
    #[error(
        "no path: the start connects to {start_links} and the goal to {goal_links} of their {tried} nearest \
         roadmap nodes (roadmap of {nodes} nodes, {edges} connections), and no chain of connections joins them"
    )]
    NoPath { start_links: usize, goal_links: usize, tried: usize, nodes: usize, edges: usize },
}

fn check(model: &RobotModel, pose: &Pose, which: &'static str) -> Result<Configuration, QueryError> {
    let ik = inverse_position(model, pose);
    match ik.violations.first() {
        Some(v) => Err(QueryError::OutOfReach { which, reason: v.to_string() }),
        None => Ok(Configuration::at(model, pose)),
    }
}

/// The cheapest route from `start` to `goal`.
pub fn query(
    model: &RobotModel,
    roadmap: &Roadmap,
    start: &Pose,
    goal: &Pose,
    opts: &QueryOptions,
) -> Result<Route, QueryError> {
    let (s, g) = (check(model, start, "start")?, check(model, goal, "goal")?);
    let length = model.characteristic_length();
    let n = roadmap.nodes.len();
    // Graph nodes 0..n are the roadmap's, n is the start, n + 1 the goal. Edge weights index `legs`.
    let mut legs: Vec<RouteLeg> = Vec::with_capacity(roadmap.edges.len() + 2 * opts.neighbours + 1);
    let mut graph: UnGraph<(), usize> = UnGraph::with_capacity(n + 2, legs.capacity());
    for _ in 0..n + 2 {
        graph.add_node(());
    }
    for e in &roadmap.edges {
        let (from, to) = (roadmap.nodes[e.a].pose, roadmap.nodes[e.b].pose);
        graph.add_edge(NodeIndex::new(e.a), NodeIndex::new(e.b), legs.len());
        legs.push(RouteLeg { from, order: e.order, via: e.via, to, cost: e.cost });
    }
    let poses: Vec<Pose> = roadmap.nodes.iter().map(|x| x.pose).collect();
    let tree = tree_of(&poses, length);
    let k = opts.neighbours.min(n);
    // Start → node and node → goal, in parallel; plus the direct start → goal maneuver.
    let mut links: Vec<(usize, usize, Configuration, Configuration)> = Vec::new();
    for i in nearest(&tree, start, length, k) {
        links.push((n, i, s, Configuration::at(model, &poses[i])));
    }
    for i in nearest(&tree, goal, length, k) {
        links.push((i, n + 1, Configuration::at(model, &poses[i]), g));
    }
    links.push((n, n + 1, s, g));
    let made: Vec<_> = links
        .par_iter()
        .map(|(a, b, ca, cb)| (*a, *b, best_via_pose(model, ca, cb, &opts.maneuver)))
        .collect();
    let (mut start_links, mut goal_links) = (0, 0);
    for (a, b, m) in made {
        let Some((order, best)) = m.best() else { continue };
        start_links += usize::from(a == n);
        goal_links += usize::from(b == n + 1);
        let from = if a == n { *start } else { poses[a] };
        let to = if b == n + 1 { *goal } else { poses[b] };
        graph.add_edge(NodeIndex::new(a), NodeIndex::new(b), legs.len());
        legs.push(RouteLeg { from, order, via: best.via.pose, to, cost: best.cost });
    }
    let goal_ix = NodeIndex::new(n + 1);
    let found = petgraph::algo::astar(
        &graph,
        NodeIndex::new(n),
        |x| x == goal_ix,
        |e| legs[*e.weight()].cost,
        |_| 0.0,
    );
    let Some((cost, path)) = found else {
        return Err(QueryError::NoPath {
            start_links,
            goal_links,
            tried: k,
            nodes: n,
            edges: roadmap.edges.len(),
        });
    };
    let route = path
        .windows(2)
        .map(|w| {
            let e = graph.find_edge(w[0], w[1]).expect("consecutive path nodes share an edge");
            let leg = legs[graph[e]];
            let forward = graph.edge_endpoints(e).expect("edge exists").0 == w[0];
            if forward { leg } else { leg.reversed() }
        })
        .collect();
    Ok(Route { legs: route, cost })
}
