//! The roadmap in other tools' formats, every node and every edge: Graphviz DOT (petgraph's `Dot`; nodes at
//! their x, y and coloured by their worst margin over the six pairs, edges weighted by drive time), GraphML
//! (typed attributes: each node's pose and kind, each edge's order, via pose, drive time, margin, cost and
//! paper cost) and the node-link JSON that networkx reads (`node_link_graph`, a multigraph: a connection
//! keeps every valid order as its own edge).
//!
//! Only text out; knows the roadmap and the margin at a node, nothing of files or the command line.

use super::{Edge, Node, NodeKind, Roadmap, worst_margin};
use crate::maneuver::Named;
use crate::model::RobotModel;
use petgraph::dot::{Config, Dot};
use petgraph::visit::EdgeRef;
use serde_json::json;
use std::fmt::Write;

/// The formats a roadmap is exported in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// Graphviz DOT ([`to_dot`]).
    Dot,
    /// GraphML ([`to_graphml`]).
    Graphml,
    /// networkx's node-link JSON ([`to_node_link_json`]).
    Json,
}

impl Named for ExportFormat {
    const ALL: &'static [Self] = &[Self::Dot, Self::Graphml, Self::Json];
    fn name(self) -> &'static str {
        match self {
            Self::Dot => "dot",
            Self::Graphml => "graphml",
            Self::Json => "json",
        }
    }
}

/// The roadmap as `format`'s text, ending with a newline.
pub fn export(model: &RobotModel, roadmap: &Roadmap, format: ExportFormat) -> String {
    match format {
        ExportFormat::Dot => to_dot(model, roadmap),
        ExportFormat::Graphml => to_graphml(model, roadmap),
        ExportFormat::Json => to_node_link_json(model, roadmap) + "\n",
    }
}

/// Graphviz points per metre of x and y (`pos`, for `neato -n`): the paper's ±40 mm box is ±400 points.
const POINTS_PER_METRE: f64 = 1e4;

/// Each node's smallest inverse condition number over the six locked pairs (for the colours).
fn margins(model: &RobotModel, roadmap: &Roadmap) -> Vec<f64> {
    roadmap.nodes().map(|n| worst_margin(model, &n.pose)).collect()
}

/// A colour from dark red (the smallest margin of the roadmap) to green (the largest).
fn colour(m: f64, lo: f64, hi: f64) -> String {
    let s = if hi > lo { ((m - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 1.0 };
    let (r, g, b) = (200.0 * (1.0 - s) + 30.0, 60.0 + 150.0 * s, 60.0);
    format!("#{:02x}{:02x}{:02x}", r as u8, g as u8, b as u8)
}

fn range(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| (lo.min(*m), hi.max(*m)))
}

/// Graphviz DOT: `neato -n2 -Tsvg` draws the nodes where they are (x, y seen from above), `dot` lays them out
/// itself. Node attributes: `pos`, the fill colour of its worst margin, `margin`, `kind`; edge attributes:
/// `len` and `drive_time` (seconds), `weight` (the faster the heavier), `order`, `margin`.
pub fn to_dot(model: &RobotModel, roadmap: &Roadmap) -> String {
    let m = margins(model, roadmap);
    let (lo, hi) = range(&m);
    // `Dot` prints weights that are `Display`; the attributes come from the roadmap by index.
    let bare = roadmap.graph.map(|_, _| "", |_, _| "");
    let node = |_, (i, _): (petgraph::graph::NodeIndex, &&str)| {
        let n = roadmap.node(i.index());
        let t = n.pose.translation;
        format!(
            "label=\"\" shape=circle width=0.14 style=filled fillcolor=\"{}\" pos=\"{:.2},{:.2}!\" margin_inv_cond={:.4} kind={}",
            colour(m[i.index()], lo, hi),
            t.x * POINTS_PER_METRE,
            t.y * POINTS_PER_METRE,
            m[i.index()],
            kind(n)
        )
    };
    let edge = |_, e: petgraph::graph::EdgeReference<&str>| {
        let w = &roadmap.graph[e.id()];
        format!(
            "len={:.3} drive_time={:.4} weight={} order=\"{}\" margin={:.4} color=\"#30508014\" penwidth=0.5",
            w.drive_time,
            w.drive_time,
            (100.0 / w.drive_time.max(0.01)).round().max(1.0),
            w.order,
            w.margin
        )
    };
    let config = [Config::NodeNoLabel, Config::EdgeNoLabel];
    format!("{:?}", Dot::with_attr_getters(&bare, &config, &edge, &node))
}

fn kind(n: &Node) -> &'static str {
    if n.kind == NodeKind::Intermediate { "intermediate" } else { "sample" }
}

const POSE: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];

/// GraphML with typed keys (every value a `double` but the kind and the order).
pub fn to_graphml(model: &RobotModel, roadmap: &Roadmap) -> String {
    let m = margins(model, roadmap);
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<graphml xmlns=\"http://graphml.graphdrawing.org/xmlns\">\n",
    );
    let mut key = |id: &str, on: &str, ty: &str| {
        let _ = writeln!(s, "  <key id=\"{on}_{id}\" for=\"{on}\" attr.name=\"{id}\" attr.type=\"{ty}\"/>");
    };
    POSE.iter().for_each(|k| key(k, "node", "double"));
    key("kind", "node", "string");
    key("worst_margin", "node", "double");
    key("order", "edge", "string");
    POSE.iter().for_each(|k| key(&format!("via_{k}"), "edge", "double"));
    NUMBERS.iter().for_each(|(k, _)| key(k, "edge", "double"));
    let _ = writeln!(s, "  <graph id=\"roadmap\" edgedefault=\"undirected\">");
    for (i, n) in roadmap.nodes().enumerate() {
        let _ = write!(s, "    <node id=\"n{i}\">");
        for (k, v) in POSE.iter().zip(n.pose.to_array()) {
            let _ = write!(s, "<data key=\"node_{k}\">{v}</data>");
        }
        let _ = writeln!(
            s,
            "<data key=\"node_kind\">{}</data><data key=\"node_worst_margin\">{}</data></node>",
            kind(n),
            m[i]
        );
    }
    for (k, (a, b, e)) in roadmap.edges().enumerate() {
        let _ = write!(s, "    <edge id=\"e{k}\" source=\"n{a}\" target=\"n{b}\">");
        let _ = write!(s, "<data key=\"edge_order\">{}</data>", e.order);
        for (name, v) in POSE.iter().zip(e.via.map(f64::from)) {
            let _ = write!(s, "<data key=\"edge_via_{name}\">{v}</data>");
        }
        for (name, v) in numbers(e) {
            let _ = write!(s, "<data key=\"edge_{name}\">{v}</data>");
        }
        let _ = writeln!(s, "</edge>");
    }
    s.push_str("  </graph>\n</graphml>\n");
    s
}

/// How one per-edge number is read from an edge.
type EdgeNumber = fn(&Edge) -> f64;

/// The per-edge numbers of GraphML and the node-link JSON: their names and how each is read from an edge.
const NUMBERS: [(&str, EdgeNumber); 6] = [
    ("drive_time", |e| e.drive_time),
    ("margin", |e| e.margin),
    ("cost", |e| e.cost),
    ("paper_cost", |e| e.paper_cost),
    ("force_use", |e| e.force_use),
    ("brake_use", |e| e.brake_use),
];

fn numbers(e: &Edge) -> impl Iterator<Item = (&'static str, f64)> + '_ {
    NUMBERS.iter().map(move |(name, get)| (*name, get(e)))
}

/// The node-link JSON of networkx (`networkx.node_link_graph(data, edges="links")`): a multigraph, the
/// roadmap's model hash, options' seed and sample count and Table II as graph attributes.
pub fn to_node_link_json(model: &RobotModel, roadmap: &Roadmap) -> String {
    let m = margins(model, roadmap);
    let nodes: Vec<serde_json::Value> = roadmap
        .nodes()
        .enumerate()
        .map(|(i, n)| {
            let mut v = json!({"id": i, "kind": kind(n), "worst_margin": m[i]});
            for (k, x) in POSE.iter().zip(n.pose.to_array()) {
                v[k] = json!(x);
            }
            v
        })
        .collect();
    let mut keys = std::collections::HashMap::<(usize, usize), usize>::new();
    let links: Vec<serde_json::Value> = roadmap
        .edges()
        .map(|(a, b, e)| {
            let key = keys.entry((a.min(b), a.max(b))).or_default();
            *key += 1;
            let mut v = json!({
                "source": a, "target": b, "key": *key - 1,
                "order": e.order.one_based(), "via": e.via.map(f64::from),
            });
            for (name, x) in numbers(e) {
                v[name] = json!(x);
            }
            v
        })
        .collect();
    let graph = json!({
        "format": super::FORMAT,
        "model_hash": roadmap.model_hash,
        "samples": roadmap.options.samples,
        "seed": roadmap.options.seed,
        "stats": roadmap.stats,
    });
    let doc = json!({"directed": false, "multigraph": true, "graph": graph, "nodes": nodes, "links": links});
    serde_json::to_string(&doc).expect("plain data serialises")
}
