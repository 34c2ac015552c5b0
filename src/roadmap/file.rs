//! The roadmap file, `rbrps-roadmap/3`: a compact binary with a versioned header and a digest. Only bytes in
//! and out; writing them to disk (atomically) is the caller's business.
//!
//! Layout (little-endian):
//! - the magic line `rbrps-roadmap/3\n` (16 bytes: `head -1` names the format);
//! - the header's length (u32) and the header, JSON: `model_hash`, the build `options`, Table II (`stats`),
//!   the counts of nodes, connections and edges, and the names of the per-edge columns that follow;
//! - the nodes: each pose exactly (translation, then the rotation matrix, 12 × f64), then one kind byte per
//!   node (0 sample, 1 intermediate);
//! - the connections, in the order built: source node (u32), target node (u32), how many edges (u8); a
//!   connection's edges follow one another;
//! - the edges, column by column: the order (u8, an index into `Order::ALL`), then every exact column (f64:
//!   `cost`, `margin`, `drive_time`, `force_use`, `brake_use` (the peak uses of the ratings for the robot's
//!   own weight), and `paper_cost` when the build's cost is not the paper's, which then is
//!   `cost` itself, capped at [`UNDEFINED_COST`]), then the via pose `[x, y, z, roll, pitch, yaw]` in single
//!   precision;
//! - the SHA-256 of everything before it (32 bytes).
//!
//! What is quantised is what the planner never reads: the via pose is for display and export, and a query
//! finds every maneuver it uses again from the robot (module `recheck`), exact via pose included. What the
//! search compares (cost, margin, drive time, the uses) and the node poses are kept to the last bit, so that
//! a roadmap read back plans exactly as the one built. A 10,000-sample k = 10 roadmap was 19.8 MB before the
//! two use columns, which add 16 bytes per edge.
//!
//! A per-edge number is one line of [`EXACT`] (the header names the columns, so a reader refuses a file
//! whose columns it does not know).

use super::route::UNDEFINED_COST;
use super::{BuildOptions, Edge, Neighbours, Node, NodeKind, Roadmap, RoadmapGraph, SamplingBox, Stats};
use crate::kinematics::Pose;
use crate::maneuver::{CostKind, ManeuverOptions, Order, PathOptions, ViaMethod, ViaSearch};
use nalgebra::{Matrix3, Rotation3, Vector3};
use petgraph::graph::NodeIndex;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The format's name, as in the magic line.
pub const FORMAT: &str = "rbrps-roadmap/3";
/// The first bytes of every roadmap file.
pub const MAGIC: &[u8; 16] = b"rbrps-roadmap/3\n";
/// Formats this program recognises but can no longer plan with (JSON files).
const OUTDATED: [&str; 2] = ["rbrps-roadmap/1", "rbrps-roadmap/2"];

/// A per-edge number kept exactly: its name in the header, how it is read from an edge and written to one.
struct Column {
    name: &'static str,
    get: fn(&Edge) -> f64,
    set: fn(&mut Edge, f64),
}

/// The exact per-edge columns, in file order (one line a field).
const EXACT: &[Column] = &[
    Column { name: "cost", get: |e| e.cost, set: |e, v| e.cost = v },
    Column { name: "margin", get: |e| e.margin, set: |e, v| e.margin = v },
    Column { name: "drive_time", get: |e| e.drive_time, set: |e, v| e.drive_time = v },
    Column { name: "force_use", get: |e| e.force_use, set: |e, v| e.force_use = v },
    Column { name: "brake_use", get: |e| e.brake_use, set: |e, v| e.brake_use = v },
];
/// Stored only when the build's cost is not the paper's (otherwise it is the cost, capped).
const PAPER_COST: Column = Column { name: "paper_cost", get: |e| e.paper_cost, set: |e, v| e.paper_cost = v };

fn columns(o: &BuildOptions) -> Vec<&'static Column> {
    let paper = o.maneuver.cost == CostKind::Paper;
    EXACT.iter().chain((!paper).then_some(&PAPER_COST)).collect()
}

/// Why a file is not a usable roadmap.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoadmapFileError {
    #[error("not an rbrps roadmap file: {0}")]
    /// Neither this format nor an older rbrps roadmap.
    Corrupt(String),
    #[error("format '{found}' is not {FORMAT}")]
    /// Another program's file, or a format this rbrps does not know.
    Foreign {
        /// The file's format.
        found: String,
    },
    #[error(
        "it is an older roadmap ({found}), without the force uses and in a layout this rbrps no longer \
         reads (it reads {FORMAT}): rebuild it"
    )]
    /// An older rbrps roadmap format.
    Outdated {
        /// The file's `format`.
        found: String,
    },
    #[error("it is damaged or was edited ({0})")]
    /// The digest does not match the content, or the file is cut short.
    Damaged(String),
    #[error(
        "it was built for another robot (model hash {file}…, this robot {current}…): build one for this robot"
    )]
    /// Built for a robot with another model hash.
    OtherModel {
        /// The file's model hash (its start).
        file: String,
        /// This robot's model hash (its start).
        current: String,
    },
    #[error("inconsistent content: {0}")]
    /// Its digest holds, but it does not hold together (an edge to a missing node, a number out of range).
    Inconsistent(String),
    /// Its digest holds, but a setting has a value this version does not know: refused, never read as a
    /// default.
    #[error("inconsistent content: unknown {setting} '{name}' (known: {})", known.join(", "))]
    UnknownName {
        /// The setting (`via method`, `via search`, `cost`, `neighbour rule`).
        setting: &'static str,
        /// The value in the file.
        name: String,
        /// The values this version knows.
        known: Vec<&'static str>,
    },
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileOptions {
    samples: usize,
    seed: u64,
    region_centre: [f64; 6],
    region_half_width: [f64; 6],
    /// "all", "radius", "nearest" with `neighbours_value`.
    neighbours: String,
    neighbours_value: f64,
    min_margin: f64,
    intermediates: bool,
    /// "robust" or "paper".
    via: String,
    /// "within_limits", "local" or "family".
    search: String,
    /// "paper" or "path".
    cost: String,
    singular_threshold: f64,
    max_length_step: f64,
    min_fraction: f64,
    max_gain: f64,
    end_tolerance: f64,
    /// Whether the forces were checked (the edges' uses computed); always, but in benchmarks.
    forces: bool,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    model_hash: String,
    options: FileOptions,
    stats: Stats,
    nodes: usize,
    connections: usize,
    edges: usize,
    /// The exact per-edge columns, in file order.
    edge_columns: Vec<String>,
}

const VIAS: [(ViaMethod, &str); 2] = [(ViaMethod::Robust, "robust"), (ViaMethod::Paper, "paper")];
const SEARCHES: [(ViaSearch, &str); 3] =
    [(ViaSearch::WithinLimits, "within_limits"), (ViaSearch::Local, "local"), (ViaSearch::Family, "family")];
const COSTS: [(CostKind, &str); 2] = [(CostKind::Paper, "paper"), (CostKind::Path, "path")];

fn name_of<T: PartialEq + Copy>(table: &[(T, &'static str)], v: T) -> String {
    table.iter().find(|(t, _)| *t == v).map(|(_, n)| n.to_string()).expect("every value has a name")
}

fn value_of<T: Copy>(
    table: &[(T, &'static str)],
    setting: &'static str,
    name: &str,
) -> Result<T, RoadmapFileError> {
    table.iter().find(|(_, n)| *n == name).map(|(t, _)| *t).ok_or_else(|| RoadmapFileError::UnknownName {
        setting,
        name: name.to_string(),
        known: table.iter().map(|(_, n)| *n).collect(),
    })
}

/// The neighbour rule's name in the file (its value is `neighbours_value`).
#[derive(Debug, Clone, Copy, PartialEq)]
enum NeighbourRule {
    All,
    Radius,
    Nearest,
}

const NEIGHBOUR_RULES: [(NeighbourRule, &str); 3] =
    [(NeighbourRule::All, "all"), (NeighbourRule::Radius, "radius"), (NeighbourRule::Nearest, "nearest")];

fn options_out(o: &BuildOptions) -> FileOptions {
    let (neighbours, neighbours_value) = match o.neighbours {
        Neighbours::All => ("all", 0.0),
        Neighbours::Radius(r) => ("radius", r),
        Neighbours::Nearest(k) => ("nearest", k as f64),
    };
    let (m, p) = (&o.maneuver, &o.maneuver.path);
    FileOptions {
        samples: o.samples,
        seed: o.seed,
        region_centre: o.region.centre,
        region_half_width: o.region.half_width,
        neighbours: neighbours.into(),
        neighbours_value,
        min_margin: o.min_margin,
        intermediates: o.intermediates,
        via: name_of(&VIAS, m.via),
        search: name_of(&SEARCHES, m.search),
        cost: name_of(&COSTS, m.cost),
        singular_threshold: p.singular_threshold,
        max_length_step: p.max_length_step,
        min_fraction: p.min_fraction,
        max_gain: p.max_gain,
        end_tolerance: p.end_tolerance,
        forces: p.forces,
    }
}

/// The path settings a reader accepts (a query re-checks maneuvers with them: they must finish).
const PATH_RANGES: [(&str, f64, f64); 5] = [
    ("singular_threshold", 0.0, 0.999),
    ("max_length_step", 1e-4, 0.1),
    ("min_fraction", 1e-6, 0.5),
    ("max_gain", 1.0, 1e3),
    ("end_tolerance", 1e-12, 1e-3),
];

fn options_in(f: &FileOptions) -> Result<BuildOptions, RoadmapFileError> {
    let values = [f.singular_threshold, f.max_length_step, f.min_fraction, f.max_gain, f.end_tolerance];
    for ((name, lo, hi), v) in PATH_RANGES.iter().zip(values) {
        if !(*lo..=*hi).contains(&v) {
            return Err(RoadmapFileError::Inconsistent(format!("{name} {v} is not in [{lo}, {hi}]")));
        }
    }
    let numbers =
        f.region_centre.iter().chain(&f.region_half_width).chain([&f.neighbours_value, &f.min_margin]);
    if numbers.into_iter().any(|v| !v.is_finite()) {
        return Err(RoadmapFileError::Inconsistent("an option is not a finite number".into()));
    }
    let neighbours = match value_of(&NEIGHBOUR_RULES, "neighbour rule", &f.neighbours)? {
        NeighbourRule::All => Neighbours::All,
        NeighbourRule::Radius => Neighbours::Radius(f.neighbours_value),
        NeighbourRule::Nearest => Neighbours::Nearest(f.neighbours_value as usize),
    };
    let path = PathOptions {
        singular_threshold: f.singular_threshold,
        max_length_step: f.max_length_step,
        min_fraction: f.min_fraction,
        max_gain: f.max_gain,
        end_tolerance: f.end_tolerance,
        forces: f.forces,
        // A roadmap is built for the robot's own weight within every rating (`build`).
        ..PathOptions::default()
    };
    let maneuver = ManeuverOptions {
        via: value_of(&VIAS, "via method", &f.via)?,
        search: value_of(&SEARCHES, "via search", &f.search)?,
        cost: value_of(&COSTS, "cost", &f.cost)?,
        path,
    };
    Ok(BuildOptions {
        samples: f.samples,
        seed: f.seed,
        region: SamplingBox { centre: f.region_centre, half_width: f.region_half_width },
        neighbours,
        min_margin: f.min_margin,
        intermediates: f.intermediates,
        maneuver,
    })
}

fn put_pose(out: &mut Vec<u8>, p: &Pose) {
    for v in p.translation.iter().chain(p.rotation.matrix().iter()) {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// The roadmap as the bytes of its file.
pub fn to_bytes(r: &Roadmap) -> Vec<u8> {
    let cols = columns(&r.options);
    let connections = connections(r);
    let header = Header {
        model_hash: r.model_hash.clone(),
        options: options_out(&r.options),
        stats: r.stats,
        nodes: r.node_count(),
        connections: connections.len(),
        edges: r.edge_count(),
        edge_columns: cols.iter().map(|c| c.name.to_string()).collect(),
    };
    let header = serde_json::to_vec(&header).expect("plain data serialises");
    let mut out = Vec::with_capacity(64 + header.len() + r.node_count() * 97 + r.edge_count() * 49);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(&header);
    r.nodes().for_each(|n| put_pose(&mut out, &n.pose));
    out.extend(r.nodes().map(|n| u8::from(n.kind == NodeKind::Intermediate)));
    for (a, b, count) in connections {
        out.extend_from_slice(&(a as u32).to_le_bytes());
        out.extend_from_slice(&(b as u32).to_le_bytes());
        out.push(count);
    }
    let order = |e: &Edge| Order::ALL.iter().position(|o| *o == e.order).expect("one of the six") as u8;
    out.extend(r.edges().map(|(_, _, e)| order(e)));
    for c in &cols {
        r.edges().for_each(|(_, _, e)| out.extend_from_slice(&(c.get)(e).to_le_bytes()));
    }
    for (_, _, e) in r.edges() {
        e.via.iter().for_each(|v| out.extend_from_slice(&v.to_le_bytes()));
    }
    let digest = Sha256::digest(&out);
    out.extend_from_slice(&digest);
    out
}

/// Runs of edges with the same two ends, in order: (source, target, edges).
fn connections(r: &Roadmap) -> Vec<(usize, usize, u8)> {
    let mut runs: Vec<(usize, usize, u8)> = Vec::new();
    for (a, b, _) in r.edges() {
        match runs.last_mut() {
            Some((x, y, n)) if (*x, *y) == (a, b) && *n < u8::MAX => *n += 1,
            _ => runs.push((a, b, 1)),
        }
    }
    runs
}

/// Reads the file's bytes in order, every read bounded by what is left.
struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], RoadmapFileError> {
        if n > self.bytes.len() {
            return Err(RoadmapFileError::Inconsistent("the content is shorter than its header says".into()));
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Ok(head)
    }

    fn f64s(&mut self, n: usize) -> Result<impl Iterator<Item = f64> + 'a, RoadmapFileError> {
        let b = self.take(n.checked_mul(8).ok_or_else(too_many)?)?;
        Ok(b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("eight bytes"))))
    }

    fn u32(&mut self) -> Result<u32, RoadmapFileError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("four bytes")))
    }
}

fn too_many() -> RoadmapFileError {
    RoadmapFileError::Inconsistent("a count is larger than any file".into())
}

/// The build options a roadmap file says it was built with, where they can be read (also from a damaged or
/// older file whose options are intact): what the command that rebuilds it needs.
pub fn options_of(bytes: &[u8]) -> Option<BuildOptions> {
    if bytes.starts_with(MAGIC) {
        let mut r = Reader { bytes: &bytes[MAGIC.len()..] };
        let len = r.u32().ok()? as usize;
        let header: Header = serde_json::from_slice(r.take(len).ok()?).ok()?;
        return options_in(&header.options).ok();
    }
    let v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
    let o = v.get("options")?;
    // `/2` files: `family` instead of `search`, no path settings but the threshold.
    let path = PathOptions::default();
    let mut opts = options_in(&FileOptions {
        samples: o.get("samples")?.as_u64()? as usize,
        seed: o.get("seed")?.as_u64()?,
        region_centre: serde_json::from_value(o.get("region_centre")?.clone()).ok()?,
        region_half_width: serde_json::from_value(o.get("region_half_width")?.clone()).ok()?,
        neighbours: o.get("neighbours")?.as_str()?.into(),
        neighbours_value: o.get("neighbours_value")?.as_f64()?,
        min_margin: o.get("min_margin")?.as_f64()?,
        intermediates: o.get("intermediates")?.as_bool()?,
        via: o.get("via")?.as_str()?.into(),
        search: "within_limits".into(),
        cost: o.get("cost")?.as_str()?.into(),
        singular_threshold: o.get("singular_threshold")?.as_f64()?,
        max_length_step: path.max_length_step,
        min_fraction: path.min_fraction,
        max_gain: path.max_gain,
        end_tolerance: path.end_tolerance,
        forces: path.forces,
    })
    .ok()?;
    if o.get("family").and_then(|f| f.as_bool()) == Some(true) {
        opts.maneuver.search = ViaSearch::Family;
    }
    Some(opts)
}

/// Refuses what is not this format: an older rbrps roadmap (JSON), another version, another file.
fn check_format(bytes: &[u8]) -> Result<(), RoadmapFileError> {
    if bytes.starts_with(MAGIC) {
        return Ok(());
    }
    if bytes.first() == Some(&b'{') {
        let format = serde_json::from_slice::<serde_json::Value>(bytes)
            .ok()
            .and_then(|v| v.get("format").and_then(|f| f.as_str()).map(str::to_string));
        return Err(match format {
            Some(f) if OUTDATED.contains(&f.as_str()) => RoadmapFileError::Outdated { found: f },
            Some(f) => RoadmapFileError::Foreign { found: f },
            None => RoadmapFileError::Corrupt("JSON without a roadmap format".into()),
        });
    }
    let line = bytes.split(|b| *b == b'\n').next().unwrap_or_default();
    match std::str::from_utf8(line) {
        Ok(l) if l.starts_with("rbrps-roadmap/") && l.len() < 40 => {
            Err(RoadmapFileError::Foreign { found: l.to_string() })
        }
        _ => Err(RoadmapFileError::Corrupt(format!("it does not start with {FORMAT}"))),
    }
}

/// The body (what the digest covers) and the digest; `Damaged` when the file is too short for both.
fn split_digest(bytes: &[u8]) -> Result<(&[u8], &[u8]), RoadmapFileError> {
    match bytes.len().checked_sub(32).filter(|n| *n >= MAGIC.len() + 4) {
        Some(body_len) => Ok(bytes.split_at(body_len)),
        None => Err(RoadmapFileError::Damaged("cut short".into())),
    }
}

/// Reads a roadmap file and checks that it was built for the robot whose hash is `model_hash`: the format,
/// the digest, the robot, then that the content holds together.
///
/// The digest is computed on one thread while the content is decoded on another (the decoder is bounded
/// by what is there, whatever the bytes say); a digest that does not match wins over whatever the decoding
/// found, exactly as if it had been checked first.
pub fn from_bytes(bytes: &[u8], model_hash: &str) -> Result<Roadmap, RoadmapFileError> {
    check_format(bytes)?;
    let (body, digest) = split_digest(bytes)?;
    let (sealed, roadmap) = rayon::join(
        || Sha256::digest(body).as_slice() == digest,
        || decode(&body[MAGIC.len()..], model_hash),
    );
    if !sealed {
        return Err(RoadmapFileError::Damaged("its digest does not match its content".into()));
    }
    roadmap
}

/// The content after the magic line, digest not included.
fn decode(content: &[u8], model_hash: &str) -> Result<Roadmap, RoadmapFileError> {
    let mut r = Reader { bytes: content };
    let len = r.u32()? as usize;
    let header: Header = serde_json::from_slice(r.take(len)?)
        .map_err(|e| RoadmapFileError::Inconsistent(format!("header: {e}")))?;
    if header.model_hash != model_hash {
        let file = header.model_hash.chars().take(12).collect();
        return Err(RoadmapFileError::OtherModel { file, current: model_hash.chars().take(12).collect() });
    }
    let options = options_in(&header.options)?;
    let cols = columns(&options);
    if header.edge_columns.iter().map(String::as_str).ne(cols.iter().map(|c| c.name)) {
        return Err(RoadmapFileError::Inconsistent(format!(
            "edge columns {:?}, this rbrps reads {:?}",
            header.edge_columns,
            cols.iter().map(|c| c.name).collect::<Vec<_>>()
        )));
    }
    let mut graph =
        RoadmapGraph::with_capacity(header.nodes.min(r.bytes.len()), header.edges.min(r.bytes.len()));
    read_nodes(&mut r, header.nodes, &mut graph)?;
    read_edges(&mut r, &header, &cols, options.maneuver.cost, &mut graph)?;
    if !r.bytes.is_empty() {
        return Err(RoadmapFileError::Inconsistent("bytes after the last edge".into()));
    }
    Ok(Roadmap { model_hash: header.model_hash, options, graph, stats: header.stats })
}

fn read_nodes(r: &mut Reader, n: usize, graph: &mut RoadmapGraph) -> Result<(), RoadmapFileError> {
    let bad = |m: String| RoadmapFileError::Inconsistent(m);
    let numbers: Vec<f64> = r.f64s(n.checked_mul(12).ok_or_else(too_many)?)?.collect();
    let kinds = r.take(n)?;
    for (k, (p, kind)) in numbers.chunks_exact(12).zip(kinds).enumerate() {
        if p.iter().any(|v| !v.is_finite()) {
            return Err(bad(format!("node {k} has a pose that is not finite")));
        }
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_column_slice(&p[3..]));
        let pose = Pose { translation: Vector3::new(p[0], p[1], p[2]), rotation };
        let kind = match kind {
            0 => NodeKind::Sample,
            1 => NodeKind::Intermediate,
            _ => {
                return Err(bad(format!(
                    "node {k} is of kind {kind}, neither sample (0) nor intermediate (1)"
                )));
            }
        };
        graph.add_node(Node { pose, kind });
    }
    Ok(())
}

fn read_edges(
    r: &mut Reader,
    h: &Header,
    cols: &[&Column],
    cost: CostKind,
    graph: &mut RoadmapGraph,
) -> Result<(), RoadmapFileError> {
    let connections = read_connections(r, h)?;
    // Every column is checked whole, in file order, before any edge is made: the first problem reported is
    // the one a column-by-column reading meets first, and the edges go straight into the graph.
    let bad = |m: String| RoadmapFileError::Inconsistent(m);
    let orders = r.take(h.edges)?;
    if let Some((k, o)) = orders.iter().enumerate().find(|(_, o)| **o as usize >= Order::ALL.len()) {
        return Err(bad(format!("edge {k} has order {o} of 6")));
    }
    let mut columns = Vec::with_capacity(cols.len());
    for c in cols {
        let column = r.take(h.edges.checked_mul(8).ok_or_else(too_many)?)?;
        if let Some((k, v)) = f64s_of(column).enumerate().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return Err(bad(format!("edge {k} has {} {v}, not a finite number ≥ 0", c.name)));
        }
        columns.push((c, column));
    }
    let vias = r.take(h.edges.checked_mul(24).ok_or_else(too_many)?)?;
    if let Some(k) = vias.chunks_exact(24).position(|v| via_of(v).iter().any(|x| !x.is_finite())) {
        return Err(bad(format!("edge {k} has a via pose that is not finite")));
    }
    let blank = Edge {
        order: Order::ALL[0],
        via: [0.0; 6],
        cost: 0.0,
        paper_cost: 0.0,
        margin: 0.0,
        drive_time: 0.0,
        force_use: 0.0,
        brake_use: 0.0,
    };
    let ends = connections.chunks_exact(9).flat_map(|c| {
        let node =
            |at: usize| NodeIndex::new(u32::from_le_bytes(c[at..at + 4].try_into().expect("four")) as usize);
        std::iter::repeat_n((node(0), node(4)), c[8] as usize)
    });
    for (k, (a, b)) in ends.enumerate() {
        let mut e = Edge { order: Order::ALL[orders[k] as usize], ..blank };
        for (c, column) in &columns {
            (c.set)(&mut e, f64::from_le_bytes(column[8 * k..8 * k + 8].try_into().expect("eight bytes")));
        }
        if cost == CostKind::Paper {
            e.paper_cost = e.cost.min(UNDEFINED_COST);
        }
        e.via = via_of(&vias[24 * k..24 * k + 24]);
        graph.add_edge(a, b, e);
    }
    Ok(())
}

/// The connections' bytes (9 a connection), each checked in order: its nodes exist and differ, it has
/// edges, and they add up to the header's count.
fn read_connections<'a>(r: &mut Reader<'a>, h: &Header) -> Result<&'a [u8], RoadmapFileError> {
    let bad = |m: String| RoadmapFileError::Inconsistent(m);
    let available = h.connections.min(r.bytes.len() / 9);
    let mut edges = 0usize;
    for (c, b) in r.bytes[..9 * available].chunks_exact(9).enumerate() {
        let (a, t) = (
            u32::from_le_bytes(b[..4].try_into().expect("four")),
            u32::from_le_bytes(b[4..8].try_into().expect("four")),
        );
        let (a, t, count) = (a as usize, t as usize, b[8]);
        if a >= h.nodes || t >= h.nodes || a == t || count == 0 {
            return Err(bad(format!(
                "connection {c} joins nodes {a} and {t} of {} with {count} edges",
                h.nodes
            )));
        }
        edges += count as usize;
    }
    // A count too large for any file reads as one the content is too short for, as reading one by one would.
    let connections = r.take(h.connections.saturating_mul(9))?;
    if edges != h.edges {
        return Err(bad(format!("the connections hold {edges} edges, the header says {}", h.edges)));
    }
    Ok(connections)
}

/// Little-endian f64s.
fn f64s_of(bytes: &[u8]) -> impl Iterator<Item = f64> + '_ {
    bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("eight bytes")))
}

/// A via pose's six single-precision numbers.
fn via_of(via: &[u8]) -> [f32; 6] {
    std::array::from_fn(|i| f32::from_le_bytes(via[4 * i..4 * i + 4].try_into().expect("four bytes")))
}

/// The name of a roadmap built for the robot `model_hash` with `opts` in this format: the hex SHA-256 of the
/// format, the hash and the options as the header records them (what the roadmap cache files entries by).
pub fn build_key(model_hash: &str, opts: &BuildOptions) -> String {
    let options = serde_json::to_vec(&options_out(opts)).expect("plain data serialises");
    let mut h = Sha256::new();
    for part in [FORMAT.as_bytes(), model_hash.as_bytes(), &options] {
        h.update((part.len() as u64).to_le_bytes());
        h.update(part);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}
