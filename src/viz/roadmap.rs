//! The roadmap in 3-D at the platform positions and as a graph (x, y of the platform, `GRAPH_SCALE` units per
//! mm), made to read at paper scale (~1,600 nodes, ~6,000 connections):
//!
//! - `roadmap/nodes`: every node, coloured by its worst singularity margin over the six locked pairs (samples
//!   larger than intermediate configurations);
//! - `roadmap/edges`: every connection through its via pose, coloured by its cost's rank (cheapest bright) and
//!   faded and thinned with it; `roadmap/backbone`: only the cheapest [`BACKBONE_FRACTION`], faint grey;
//! - `roadmap/route` (thick, red) and `roadmap/route/nodes` (the nodes it passes, labelled with their number),
//!   logged last so they draw on top;
//! - `graph/roadmap` (every node and connection), `graph/nodes` (every node, faded, no connections),
//!   `graph/route` (the route's nodes, labelled, with arrows from start to goal). Rerun's graph view cannot
//!   colour, fade or thin single edges, and at paper scale even the cheapest twentieth of them is a web
//!   (cheap maneuvers join nodes far apart in x, y), so its "route" tab shows the route over the nodes alone.
//!
//! The blueprint shows the route over the backbone (3-D) or the nodes (graph) in one tab and the whole
//! roadmap in another.

use super::{VizError, colors};
use crate::kinematics::Pose;
use crate::model::RobotModel;
use crate::roadmap::{NodeKind, Roadmap, Route, worst_margin};
use rerun::{Color, GraphEdges, GraphNodes, LineStrips3D, Points3D, RecordingStream};

/// Graph-view units per millimetre of platform position.
pub const GRAPH_SCALE: f64 = 10.0;
/// The share of connections, cheapest first, that the 3-D "route" tab shows (faint, under the route).
pub const BACKBONE_FRACTION: f64 = 0.1;
// 3-D sizes in UI points (negative radii): the roadmap spans a few centimetres and must read at any zoom.
/// Node radii: samples, intermediate configurations, the route's nodes.
const NODE: [f32; 3] = [-2.5, -1.5, -4.0];
/// Connection radii: the cheapest and the costliest (faded between), the backbone, the route.
const EDGE: [f32; 4] = [-1.2, -0.4, -0.6, -3.0];

fn p3(p: &Pose) -> [f32; 3] {
    let t = p.translation;
    [t.x as f32, t.y as f32, t.z as f32]
}

/// Graph position of a pose: x right, y up (the graph view's y axis points down).
fn p2(p: &Pose) -> [f32; 2] {
    let t = p.translation;
    [(t.x * 1e3 * GRAPH_SCALE) as f32, (-t.y * 1e3 * GRAPH_SCALE) as f32]
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// Each edge's cost rank in [0, 1] (0 = the cheapest): ranks, not costs, so that a few very costly
/// connections do not squash the others into one colour.
fn cost_ranks(roadmap: &Roadmap) -> Vec<f64> {
    let costs: Vec<f64> = roadmap.edges().map(|(_, _, e)| e.cost).collect();
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]));
    let last = order.len().saturating_sub(1).max(1) as f64;
    let mut rank = vec![0.0; order.len()];
    for (r, &e) in order.iter().enumerate() {
        rank[e] = r as f64 / last;
    }
    rank
}

/// Logs `roadmap` (and `route`, when a plan went through it), all static.
pub fn log_roadmap(
    rec: &RecordingStream,
    model: &RobotModel,
    roadmap: &Roadmap,
    route: Option<&Route>,
) -> Result<(), VizError> {
    let margins: Vec<f64> = roadmap.nodes().map(|n| worst_margin(model, &n.pose)).collect();
    let (mlo, mhi) = range(margins.iter().copied());
    let node_colors: Vec<Color> = margins.iter().map(|m| colors::scaled(*m, mlo, mhi)).collect();
    let radii: Vec<f32> =
        roadmap.nodes().map(|n| if n.kind == NodeKind::Sample { NODE[0] } else { NODE[1] }).collect();
    rec.log_static(
        "roadmap/nodes",
        &Points3D::new(roadmap.nodes().map(|n| p3(&n.pose)))
            .with_colors(node_colors.clone())
            .with_radii(radii),
    )?;
    let rank = cost_ranks(roadmap);
    let strips: Vec<[[f32; 3]; 3]> = roadmap
        .edges()
        .map(|(a, b, e)| {
            [p3(&roadmap.node(a).pose), [e.via[0], e.via[1], e.via[2]], p3(&roadmap.node(b).pose)]
        })
        .collect();
    // Cheap connections bright, opaque and wide; costly ones dark, faint and thin.
    rec.log_static(
        "roadmap/edges",
        &LineStrips3D::new(strips.iter().copied())
            .with_colors(
                rank.iter().map(|r| colors::with_alpha(colors::ramp(1.0 - r), (130.0 - 110.0 * r) as u8)),
            )
            .with_radii(rank.iter().map(|r| EDGE[0] + (EDGE[1] - EDGE[0]) * *r as f32)),
    )?;
    let backbone: Vec<usize> = (0..strips.len()).filter(|&e| rank[e] <= BACKBONE_FRACTION).collect();
    rec.log_static(
        "roadmap/backbone",
        &LineStrips3D::new(backbone.iter().map(|&e| strips[e]))
            .with_colors(
                backbone
                    .iter()
                    .map(|&e| colors::with_alpha(colors::FAINT, (50.0 - 300.0 * rank[e]).max(18.0) as u8)),
            )
            .with_radii([EDGE[2]]),
    )?;
    log_graph(rec, roadmap, &node_colors)?;
    if let Some(route) = route {
        log_route(rec, roadmap, route)?;
    }
    Ok(())
}

/// The roadmap as a graph: whole, and its nodes alone (faded, under the route).
fn log_graph(rec: &RecordingStream, roadmap: &Roadmap, node_colors: &[Color]) -> Result<(), VizError> {
    let ids: Vec<String> = (0..roadmap.node_count()).map(|i| format!("n{i}")).collect();
    let nodes = |radius: f32, alpha: Option<u8>| {
        GraphNodes::new(ids.clone())
            .with_positions(roadmap.nodes().map(|n| p2(&n.pose)))
            .with_colors(node_colors.iter().map(|c| alpha.map_or(*c, |a| colors::with_alpha(*c, a))))
            .with_labels((0..roadmap.node_count()).map(|i| i.to_string()))
            .with_show_labels(false)
            .with_radii([radius])
    };
    let edge = |(a, b, _): (usize, usize, _)| (ids[a].clone(), ids[b].clone());
    rec.log_static("graph/roadmap", &nodes(5.0, None))?;
    rec.log_static("graph/roadmap", &GraphEdges::new(roadmap.edges().map(edge)).with_undirected_edges())?;
    rec.log_static("graph/nodes", &nodes(3.0, Some(110)))?;
    Ok(())
}

/// The route in 3-D (through its via poses, and the nodes it passes) and on the graph (its own nodes, drawn
/// over the roadmap's).
fn log_route(rec: &RecordingStream, roadmap: &Roadmap, route: &Route) -> Result<(), VizError> {
    rec.log_static(
        "roadmap/route",
        &LineStrips3D::new(route.legs.iter().map(|l| [p3(&l.from), p3(&l.via), p3(&l.to)]))
            .with_colors([colors::ROUTE])
            .with_radii([EDGE[3]]),
    )?;
    let name = |p: &Pose, fallback: &str| {
        roadmap.nodes().position(|n| n.pose == *p).map_or(fallback.to_string(), |i| format!("n{i}"))
    };
    let Some(first) = route.legs.first() else { return Ok(()) };
    let mut poses = vec![first.from];
    let mut ids = vec![name(&first.from, "start")];
    for (k, leg) in route.legs.iter().enumerate() {
        let last = k + 1 == route.legs.len();
        poses.push(leg.to);
        ids.push(name(&leg.to, if last { "goal" } else { "via" }));
    }
    let labels: Vec<String> = ids
        .iter()
        .enumerate()
        .map(|(k, id)| match k {
            0 => "start".to_string(),
            k if k + 1 == ids.len() => "goal".to_string(),
            _ => id.trim_start_matches('n').to_string(),
        })
        .collect();
    rec.log_static(
        "roadmap/route/nodes",
        &Points3D::new(poses.iter().map(p3))
            .with_colors([colors::ROUTE])
            .with_radii([NODE[2]])
            .with_labels(labels.clone()),
    )?;
    rec.log_static(
        "graph/route",
        &GraphNodes::new(ids.clone())
            .with_positions(poses.iter().map(p2))
            .with_colors([colors::ROUTE])
            .with_labels(labels)
            .with_radii([9.0]),
    )?;
    rec.log_static(
        "graph/route",
        &GraphEdges::new(ids.windows(2).map(|w| (w[0].clone(), w[1].clone()))).with_directed_edges(),
    )?;
    Ok(())
}
