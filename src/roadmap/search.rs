//! The graph search of a query: petgraph's [`astar`] over the product of the query's graph (the roadmap's,
//! with the start and the goal linked in) with the locked pair, so that a switch between two maneuvers is
//! paid only where the next maneuver does not start with the pair the last one ended with.
//!
//! The product graph is never built: [`Product`] implements petgraph's graph traits over the roadmap's
//! [`RoadmapGraph`](super::RoadmapGraph), a state being `node × 7 + locked pair` (6: every brake locked, the
//! start only). The measure is the additive part of a route's tally ([`Price`], ordered by the objective's
//! [`Rank`]), so that the search compares exactly the sums the objective compares. `astar` rather than
//! `dijkstra` because petgraph's `dijkstra` gives distances without the path; its heuristic is the drive
//! time at the actuator speed limits straight to the goal's lengths, a lower bound of any route's drive
//! time (a maneuver drives through its via pose, and the slowest leg's time obeys the triangle inequality),
//! with the fewest usable legs to the goal as a lower bound of the lock steps (each leg has at least one),
//! counted only for the ranks whose key reads lock steps ([`Rank::COUNTS_LOCK_STEPS`]).
//! Both are consistent, so the search's answer is the cheapest route whatever the bound; the lock steps'
//! bound spares the default objective (lock steps first) from expanding every state with fewer lock steps
//! than the best route, which on a 10,000-node roadmap was most of the graph.
//!
//! Custom: the widest path (the best achievable smallest margin, or the smallest peak use of the ratings), a
//! bottleneck that no petgraph algorithm computes (a max–min, not a sum: no `Measure`).
//!
//! A leg is usable when its margin is at least the search's floor and its peak use of the ratings at most
//! its `max_use`. A roadmap edge's use is the stored one (the robot's own weight) or, under another load, a
//! lower bound until the re-check replaces it ([`Uses`]).
//!
//! Knows the graph of maneuvers and their prices ([`LegCost`]); nothing of poses or kinematics.

use super::RoadmapGraph;
use super::objective::{ByCost, BySwitches, ByTime, LegCost, Objective, Price, Rank, SwitchTiming};
use crate::kinematics::LockedPair;
use crate::maneuver::Order;
use petgraph::algo::astar;
use petgraph::graph::{EdgeIndex, NodeIndex};
use petgraph::visit::{
    Data, EdgeRef, GraphBase, GraphRef, IntoEdgeReferences, IntoEdges, IntoNeighbors, Visitable,
};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap, HashSet};

/// A leg of the query's graph: a roadmap edge (its index), or a link the query made (the roadmap's edge
/// count plus the link's index).
pub type LegId = usize;

/// A route through the graph: legs with the direction each is driven in (`true`: as found).
pub type Path = Vec<(LegId, bool)>;

/// The query's graph: the roadmap's nodes and edges, the start (node `n`) and the goal (`n + 1`), and the
/// links the query found between them and their nearest nodes.
pub struct Graph<'a> {
    roadmap: &'a RoadmapGraph,
    /// The links: (from, to, price as found).
    links: Vec<(usize, usize, LegCost)>,
    /// Per node, the links that touch it.
    linked: HashMap<usize, Vec<usize>>,
    /// Roadmap edges whose price the re-check corrected (`None`: the maneuver is not valid).
    corrected: HashMap<usize, Option<LegCost>>,
    /// How a roadmap edge's peak use is priced until it is corrected.
    uses: Uses,
}

/// A roadmap edge's peak use of the ratings as the search first prices it.
pub enum Uses {
    /// The stored use (the query's load is the build's).
    Stored,
    /// A lower bound per edge under the query's load (an empty vector: 0 for every edge).
    Bounds(Vec<f64>),
}

impl<'a> Graph<'a> {
    /// The roadmap's graph with two more nodes (the start and the goal) and no links yet, its edges' uses
    /// priced by `uses`.
    pub fn new(roadmap: &'a RoadmapGraph, uses: Uses) -> Self {
        let (links, linked, corrected) = (Vec::new(), HashMap::new(), HashMap::new());
        Self { roadmap, links, linked, corrected, uses }
    }

    /// Nodes, the start and the goal included.
    pub fn nodes(&self) -> usize {
        self.roadmap.node_count() + 2
    }

    /// Adds the maneuver `leg` from `a` to `b` (it can be driven backwards from `b` to `a`).
    pub fn link(&mut self, a: usize, b: usize, leg: LegCost) -> LegId {
        let k = self.links.len();
        self.links.push((a, b, leg));
        self.linked.entry(a).or_default().push(k);
        self.linked.entry(b).or_default().push(k);
        self.roadmap.edge_count() + k
    }

    /// Replaces a roadmap edge's price by what the re-check found (`None`: it is not a valid maneuver).
    pub fn correct(&mut self, leg: LegId, price: Option<LegCost>) {
        self.corrected.insert(leg, price);
    }

    /// The leg as found: its two ends and its price (`None` for a roadmap edge the re-check refused).
    pub fn leg(&self, k: LegId) -> (usize, usize, Option<LegCost>) {
        let m = self.roadmap.edge_count();
        if k >= m {
            let (a, b, leg) = self.links[k - m];
            return (a, b, Some(leg));
        }
        let (a, b) = self.roadmap.edge_endpoints(EdgeIndex::new(k)).expect("an edge of the roadmap");
        let corrected = if self.corrected.is_empty() { None } else { self.corrected.get(&k) };
        let price = match corrected {
            Some(p) => *p,
            None => {
                let e = &self.roadmap[EdgeIndex::new(k)];
                let peak_use = match &self.uses {
                    Uses::Stored => e.force_use.max(e.brake_use),
                    Uses::Bounds(b) => b.get(k).copied().unwrap_or(0.0),
                };
                Some(LegCost {
                    order: e.order,
                    cost: e.cost,
                    margin: e.margin,
                    drive_time: e.drive_time,
                    peak_use,
                })
            }
        };
        (a.index(), b.index(), price)
    }

    /// The legs at `node`: (the other end, the leg, driven as found).
    fn at(&self, node: usize) -> impl Iterator<Item = (usize, LegId, bool)> + '_ {
        let roadmap = (node < self.roadmap.node_count()).then(|| {
            self.roadmap.edges(NodeIndex::new(node)).map(move |e| {
                let forward = self.roadmap.edge_endpoints(e.id()).is_some_and(|(a, _)| a.index() == node);
                (e.target().index(), e.id().index(), forward)
            })
        });
        let m = self.roadmap.edge_count();
        let links = self.linked.get(&node).into_iter().flatten().map(move |&k| {
            let (a, b, _) = self.links[k];
            if a == node { (b, m + k, true) } else { (a, m + k, false) }
        });
        roadmap.into_iter().flatten().chain(links)
    }
}

/// The leg as driven: backwards swaps its two pairs.
pub fn driven(leg: LegCost, forward: bool) -> LegCost {
    if forward {
        leg
    } else {
        LegCost { order: Order { first: leg.order.second, second: leg.order.first }, ..leg }
    }
}

/// State index: node × 7 + the locked pair's index (6: every brake locked, only at the start).
fn state(node: usize, locked: Option<LockedPair>) -> usize {
    node * 7 + locked.map_or(6, |p| LockedPair::ALL.iter().position(|q| *q == p).expect("one of the six"))
}

fn locked_of(state: usize) -> Option<LockedPair> {
    LockedPair::ALL.get(state % 7).copied()
}

/// The product of the query's graph with the locked pair, for the legs whose margin is at least `floor` and
/// whose peak use is at most `max_use`.
struct Product<'g, 'a, R> {
    graph: &'g Graph<'a>,
    floor: f64,
    max_use: f64,
    timing: &'g SwitchTiming,
    rank: std::marker::PhantomData<R>,
}

impl<R> Clone for Product<'_, '_, R> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<R> Copy for Product<'_, '_, R> {}

/// One move in the product graph: driving a leg from one state to the next.
#[derive(Debug, Clone, Copy)]
struct Move<R> {
    from: usize,
    to: usize,
    leg: (LegId, bool),
    price: Price<R>,
}

impl<R: Copy> EdgeRef for Move<R> {
    type NodeId = usize;
    type EdgeId = (LegId, bool);
    type Weight = Price<R>;
    fn source(&self) -> usize {
        self.from
    }
    fn target(&self) -> usize {
        self.to
    }
    fn weight(&self) -> &Price<R> {
        &self.price
    }
    fn id(&self) -> (LegId, bool) {
        self.leg
    }
}

impl<R> GraphBase for Product<'_, '_, R> {
    type EdgeId = (LegId, bool);
    type NodeId = usize;
}

impl<R> GraphRef for Product<'_, '_, R> {}

impl<R> Data for Product<'_, '_, R> {
    type NodeWeight = ();
    type EdgeWeight = Price<R>;
}

impl<R> Product<'_, '_, R> {
    /// Leg `k` as found, where the search may use it: valid, its margin at least the floor, its peak use at
    /// most the cap.
    fn usable(&self, k: LegId) -> Option<LegCost> {
        self.graph.leg(k).2.filter(|l| l.margin >= self.floor && l.peak_use <= self.max_use)
    }
}

impl<'g, R: Rank> Product<'g, '_, R> {
    /// The moves out of state `s`.
    fn moves(self, s: usize) -> impl Iterator<Item = Move<R>> + 'g {
        let (graph, timing) = (self.graph, self.timing);
        let locked = locked_of(s);
        graph.at(s / 7).filter_map(move |(to, k, forward)| {
            let leg = self.usable(k)?;
            let leg = driven(leg, forward);
            let price = Price::of(locked, &leg, timing);
            Some(Move { from: s, to: state(to, Some(leg.order.second)), leg: (k, forward), price })
        })
    }
}

impl<'g, R: Rank> IntoNeighbors for Product<'g, '_, R> {
    type Neighbors = Box<dyn Iterator<Item = usize> + 'g>;
    fn neighbors(self, s: usize) -> Self::Neighbors {
        Box::new(self.moves(s).map(|m| m.to))
    }
}

impl<'g, R: Rank> IntoEdges for Product<'g, '_, R> {
    type Edges = Box<dyn Iterator<Item = Move<R>> + 'g>;
    fn edges(self, s: usize) -> Self::Edges {
        Box::new(self.moves(s))
    }
}

impl<'g, R: Rank> IntoEdgeReferences for Product<'g, '_, R> {
    type EdgeRef = Move<R>;
    type EdgeReferences = Box<dyn Iterator<Item = Move<R>> + 'g>;
    fn edge_references(self) -> Self::EdgeReferences {
        Box::new((0..self.graph.nodes() * 7).flat_map(move |s| self.moves(s)))
    }
}

impl<R> Visitable for Product<'_, '_, R> {
    type Map = HashSet<usize>;
    fn visit_map(&self) -> HashSet<usize> {
        HashSet::new()
    }
    fn reset_map(&self, map: &mut HashSet<usize>) {
        map.clear();
    }
}

/// What a search is asked: from where to where, and the legs it may use.
pub struct Ends<'f> {
    /// The start node.
    pub start: usize,
    /// The goal node.
    pub goal: usize,
    /// The smallest margin a leg may have.
    pub floor: f64,
    /// The largest peak use of the ratings a leg may have.
    pub max_use: f64,
    /// A lower bound of the drive time from a node to the goal (0 is one).
    pub to_goal: &'f mut dyn FnMut(usize) -> f64,
}

/// The cheapest path from `start` to `goal` under `objective` using only legs with a margin of at least
/// `floor` and a peak use of at most `max_use` (`force` ranks as the default objective does: its search
/// is the default's among the legs that keep its peak).
pub fn shortest(g: &Graph, ends: Ends, objective: Objective, timing: &SwitchTiming) -> Option<Path> {
    match objective {
        Objective::Paper => shortest_by::<ByCost>(g, ends, timing),
        Objective::Switches | Objective::Safe | Objective::Force => {
            shortest_by::<BySwitches>(g, ends, timing)
        }
        Objective::Time | Objective::Margin => shortest_by::<ByTime>(g, ends, timing),
    }
}

fn shortest_by<R: Rank>(g: &Graph, ends: Ends, t: &SwitchTiming) -> Option<Path> {
    let Ends { start, goal, floor, max_use, to_goal } = ends;
    let product = Product::<R> { graph: g, floor, max_use, timing: t, rank: std::marker::PhantomData };
    // The lock steps' bound only where the rank reads them (it changes no other rank's order).
    let legs = if R::COUNTS_LOCK_STEPS { legs_to(g, goal, |k| product.usable(k).is_some()) } else { vec![] };
    let heuristic = |s: usize| Price::<R>::bound(legs.get(s / 7).copied().unwrap_or(0), to_goal(s / 7));
    let (_, states) = astar(product, state(start, None), |s| s / 7 == goal, |m| m.price, heuristic)?;
    // The moves between consecutive states: the cheapest (the first of equals), as the search relaxed them.
    let mut sum = Price::<R>::default();
    let mut path = Vec::with_capacity(states.len().saturating_sub(1));
    for w in states.windows(2) {
        let best =
            product.moves(w[0]).filter(|m| m.to == w[1]).fold(
                None,
                |best: Option<Move<R>>, m| match best {
                    Some(b) if (sum + b.price).partial_cmp(&(sum + m.price)) != Some(Ordering::Greater) => {
                        Some(b)
                    }
                    _ => Some(m),
                },
            )?;
        sum = sum + best.price;
        path.push(best.leg);
    }
    Some(path)
}

/// The fewest legs from each node to `goal` through the legs `usable` lets through (a breadth-first search;
/// [`UNREACHABLE`] where there is no such route). Every leg has at least one lock step (its switch at the via
/// pose), so this bounds the lock steps still to come from below.
fn legs_to(g: &Graph, goal: usize, usable: impl Fn(LegId) -> bool) -> Vec<u32> {
    let mut legs = vec![UNREACHABLE; g.nodes()];
    legs[goal] = 0;
    let mut queue = std::collections::VecDeque::from([goal]);
    while let Some(node) = queue.pop_front() {
        let next = legs[node] + 1;
        // Legs are driven both ways, so the legs at a node are also the legs into it.
        for (from, k, _) in g.at(node) {
            if legs[from] == UNREACHABLE && usable(k) {
                legs[from] = next;
                queue.push_back(from);
            }
        }
    }
    legs
}

/// [`legs_to`] of a node with no route to the goal: any bound is a lower bound there; this one keeps the
/// search's sums of lock steps far from overflowing.
const UNREACHABLE: u32 = 1 << 20;

/// The largest smallest margin of any path from `start` to `goal` through legs of a peak use of at most
/// `max_use` (a widest-path search), or `None` when the two are not connected.
pub fn widest(g: &Graph, ends: (usize, usize), max_use: f64) -> Option<f64> {
    widest_by(g, ends, max_use, |l| l.margin)
}

/// The largest smallest `width_of` the legs of any path from `start` to `goal` through legs of a peak use
/// of at most `max_use` (with `−peak_use`: the smallest peak use), or `None` when the two are not connected.
pub fn widest_by(
    g: &Graph,
    (start, goal): (usize, usize),
    max_use: f64,
    width_of: impl Fn(&LegCost) -> f64,
) -> Option<f64> {
    let mut width = vec![f64::NEG_INFINITY; g.nodes()];
    width[start] = f64::INFINITY;
    let mut heap = BinaryHeap::from([Widest(f64::INFINITY, start)]);
    let mut done = vec![false; g.nodes()];
    while let Some(Widest(_, node)) = heap.pop() {
        if std::mem::replace(&mut done[node], true) {
            continue;
        }
        if node == goal {
            return Some(width[goal]);
        }
        for (to, k, _) in g.at(node) {
            let Some(leg) = g.leg(k).2.filter(|l| l.peak_use <= max_use) else { continue };
            let w = width[node].min(width_of(&leg));
            if w > width[to] && !done[to] {
                width[to] = w;
                heap.push(Widest(w, to));
            }
        }
    }
    None
}

/// A max-heap entry by width; ties by the smaller node, so that the search is deterministic.
struct Widest(f64, usize);

impl PartialEq for Widest {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Widest {}
impl PartialOrd for Widest {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Widest {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0).then(other.1.cmp(&self.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::roadmap::objective::Tally;

    fn leg(order: usize, drive_time: f64, margin: f64, cost: f64) -> LegCost {
        LegCost { order: Order::ALL[order], cost, margin, drive_time, peak_use: 1.0 - margin }
    }

    /// Start 0, goal 3 (of an empty roadmap: every node is linked): a direct slow risky leg, and a two-leg
    /// route through 1 that chains its pairs, and one through 2 that does not.
    fn graph(roadmap: &RoadmapGraph) -> Graph<'_> {
        let mut g = Graph::new(roadmap, Uses::Stored);
        g.link(0, 3, leg(0, 5.0, 0.03, 0.1)); // direct: 1 switch, 5 s, margin 0.03
        g.link(0, 1, leg(0, 1.0, 0.2, 1.0)); // ends with 3,4 locked
        g.link(1, 3, leg(5, 1.0, 0.2, 1.0)); // starts with 3,4: no switch between
        g.link(0, 2, leg(0, 0.9, 0.1, 1.0));
        g.link(2, 3, leg(1, 0.9, 0.1, 1.0)); // starts with 1,3: one more switch
        g
    }

    /// An empty roadmap of two nodes: the query's graph has four.
    fn two() -> RoadmapGraph {
        let pose = crate::kinematics::Pose::from_array([0.0; 6]);
        let node = crate::roadmap::Node { pose, kind: crate::roadmap::NodeKind::Sample };
        let mut r = RoadmapGraph::default();
        r.add_node(node);
        r.add_node(node);
        r
    }

    /// No lower bound (Dijkstra).
    fn ends((start, goal): (usize, usize), floor: f64) -> Ends<'static> {
        let to_goal: &'static mut dyn FnMut(usize) -> f64 = Box::leak(Box::new(|_| 0.0));
        Ends { start, goal, floor, max_use: f64::INFINITY, to_goal }
    }

    fn totals(g: &Graph, p: &Path) -> Tally {
        let legs: Vec<LegCost> = p.iter().map(|&(k, f)| driven(g.leg(k).2.unwrap(), f)).collect();
        Tally::of(&legs, &SwitchTiming::default())
    }

    #[test]
    fn each_objective_finds_its_route() {
        let r = two();
        let g = graph(&r);
        let t = SwitchTiming::default(); // a switch 0.09 s, the first lock 0.05 s
        let run = |o, floor, t: &SwitchTiming| shortest(&g, ends((0, 3), floor), o, t).unwrap();
        let any = f64::NEG_INFINITY;
        assert_eq!(run(Objective::Paper, any, &t), vec![(0, true)], "cheapest 1/n");
        assert_eq!(run(Objective::Switches, any, &t), vec![(0, true)], "one switch");
        // Through 2: 1.8 s + 0.05 + 3 × 0.09 = 2.12 s; through 1: 2.0 s + 0.05 + 2 × 0.09 = 2.23 s.
        assert_eq!(run(Objective::Time, any, &t), vec![(3, true), (4, true)]);
        assert!((totals(&g, &vec![(3, true), (4, true)]).duration() - 2.12).abs() < 1e-12);
        // With slow brakes the chained route (one switch fewer) is faster.
        let slow = SwitchTiming { engage: 0.5, ..t };
        assert_eq!(run(Objective::Time, any, &slow), vec![(1, true), (2, true)]);
        assert_eq!(widest(&g, (0, 3), f64::INFINITY), Some(0.2));
        assert_eq!(
            widest_by(&g, (0, 3), f64::INFINITY, |l| -l.peak_use),
            Some(-0.8),
            "the smallest peak use"
        );
        assert_eq!(widest(&g, (0, 3), 0.75), None, "every leg peaks above the use cap");
        assert_eq!(run(Objective::Time, 0.2, &t), vec![(1, true), (2, true)], "the margin floor");
    }

    #[test]
    fn backwards_legs_swap_their_pairs() {
        let r = two();
        let g = graph(&r);
        let back = driven(g.leg(1).2.unwrap(), false);
        assert_eq!(back.order.first, Order::ALL[0].second);
        assert_eq!(back.order.second, Order::ALL[0].first);
        let p = shortest(&g, ends((3, 0), f64::NEG_INFINITY), Objective::Switches, &SwitchTiming::default());
        assert_eq!(p, Some(vec![(0, false)]));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]

        /// On random graphs the search with the lock steps' bound finds a route as cheap as the search
        /// without any bound (Dijkstra over the product), and the bound never exceeds what is left.
        #[test]
        fn the_bound_changes_no_cost(links in proptest::collection::vec(
                                         (0usize..12, 0usize..12, 0usize..6, 0.1f64..3.0, 0.0f64..0.3), 1..60),
                                     floor in 0.0f64..0.2) {
            let pose = crate::kinematics::Pose::from_array([0.0; 6]);
            let node = crate::roadmap::Node { pose, kind: crate::roadmap::NodeKind::Sample };
            let mut r = RoadmapGraph::default();
            (0..10).for_each(|_| { r.add_node(node); });
            let mut g = Graph::new(&r, Uses::Stored);
            for &(a, b, order, time, margin) in &links {
                if a != b {
                    g.link(a, b, leg(order, time, margin, 1.0));
                }
            }
            let t = SwitchTiming::default();
            let bounded = shortest_by::<BySwitches>(&g, ends((10, 11), floor), &t);
            let product = Product::<BySwitches> { graph: &g, floor, max_use: f64::INFINITY, timing: &t,
                                                 rank: std::marker::PhantomData };
            let plain = astar(product, state(10, None), |s| s / 7 == 11, |m| m.price, |_| Price::default());
            proptest::prop_assert_eq!(bounded.is_some(), plain.is_some());
            if let (Some(path), Some((cost, _))) = (bounded, plain) {
                let tally = totals(&g, &path);
                proptest::prop_assert_eq!(tally.lock_steps, cost.lock_steps as usize);
                proptest::prop_assert!((tally.duration() - cost.duration()).abs() <= 1e-12);
                proptest::prop_assert!(legs_to(&g, 11, |k| product.usable(k).is_some())[10] as usize <= path.len());
            }
        }
    }

    #[test]
    fn unconnected_nodes_have_no_path() {
        let r = two();
        let mut g = Graph::new(&r, Uses::Stored);
        g.link(0, 1, leg(0, 1.0, 0.1, 1.0));
        let t = SwitchTiming::default();
        assert_eq!(shortest(&g, ends((0, 2), 0.0), Objective::Time, &t), None);
        assert_eq!(widest(&g, (0, 2), f64::INFINITY), None);
        assert_eq!(shortest(&g, ends((0, 1), 0.5), Objective::Time, &t), None, "floor");
        assert!(shortest(&g, ends((0, 1), 0.0), Objective::Time, &t).is_some());
    }
}
