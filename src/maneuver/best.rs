//! BestViaPose (Algorithm 1): the six orders, each with its status; the valid one with the lowest cost wins.

use super::path::{Drive, Motion, PathOptions, drive};
use super::via::{ViaMethod, ViaTarget, via_family, via_pose};
use super::{Order, Status};
use crate::kinematics::{LockedPair, Pose, inverse_position, singularity};
use crate::model::RobotModel;

/// How a maneuver is priced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum CostKind {
    /// The paper: `1/n` at the via pose (eq. 25); where the two locked pairs meet, the worse of the two.
    #[default]
    Paper,
    /// `1/margin`, the smallest inverse condition number of the line matrix along both motions.
    Path,
}

/// Which via pose to use for each order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ViaSearch {
    /// The local via pose of `method` (the paper's Candidate, or its robust version).
    #[default]
    Local,
    /// Beyond the paper: search the 2-D family of via poses (the robust solver's distinct solutions, each
    /// at several heights) for the valid one with the largest path margin.
    Family,
}

/// All settings of maneuver evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ManeuverOptions {
    pub via: ViaMethod,
    pub search: ViaSearch,
    pub cost: CostKind,
    pub path: PathOptions,
}

/// A configuration of SPEC §1: a pose with its lengths and phi.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Configuration {
    pub pose: Pose,
    pub lengths: [f64; 4],
    pub phi: [f64; 4],
}

impl Configuration {
    pub fn at(model: &RobotModel, pose: &Pose) -> Self {
        let ik = inverse_position(model, pose);
        Self { pose: *pose, lengths: ik.lengths(), phi: ik.phi() }
    }
}

/// One candidate maneuver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub order: Order,
    pub status: Status,
    /// The via pose, when one was found.
    pub via: Option<Configuration>,
    /// The cost, for valid candidates.
    pub cost: Option<f64>,
    /// Smallest margin along both motions, for valid candidates.
    pub min_margin: Option<f64>,
    /// Tracking steps of both motions.
    pub steps: usize,
}

/// All six candidates and the best.
#[derive(Debug, Clone, PartialEq)]
pub struct Maneuver {
    pub candidates: [Candidate; 6],
    /// Index into `candidates` of the valid candidate with the lowest cost.
    pub best: Option<usize>,
}

impl Maneuver {
    pub fn best(&self) -> Option<&Candidate> {
        self.best.map(|b| &self.candidates[b])
    }
}

/// Evaluates the six orders from `start` to `goal` and picks the best (Algorithm 1).
pub fn best_via_pose(
    model: &RobotModel,
    start: &Configuration,
    goal: &Configuration,
    opts: &ManeuverOptions,
) -> Maneuver {
    let candidates = Order::ALL.map(|order| candidate(model, order, start, goal, opts));
    let best = candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.status == Status::Valid)
        .min_by(|a, b| a.1.cost.unwrap_or(f64::INFINITY).total_cmp(&b.1.cost.unwrap_or(f64::INFINITY)))
        .map(|(i, _)| i);
    Maneuver { candidates, best }
}

/// Evaluates one order.
pub fn candidate(
    model: &RobotModel,
    order: Order,
    start: &Configuration,
    goal: &Configuration,
    opts: &ManeuverOptions,
) -> Candidate {
    let target = ViaTarget::new(&order, &start.phi, &goal.phi);
    let fail = |status, via| Candidate { order, status, via, cost: None, min_margin: None, steps: 0 };
    match opts.search {
        ViaSearch::Local => {
            let Some(via) = via_pose(model, &start.pose, &target, opts.via) else {
                return fail(Status::NoConvergence, None);
            };
            evaluate_via(model, order, start, goal, &Configuration::at(model, &via), opts)
        }
        ViaSearch::Family => {
            let mut best: Option<Candidate> = None;
            let mut first_failure: Option<Candidate> = None;
            for via in via_family(model, &start.pose, &target) {
                for dz in [0.0, -0.01, 0.01, -0.02, 0.02] {
                    let mut p = via;
                    p.translation.z += dz;
                    let c = evaluate_via(model, order, start, goal, &Configuration::at(model, &p), opts);
                    if c.status == Status::Valid {
                        if best.is_none_or(|b| c.min_margin > b.min_margin) {
                            best = Some(c);
                        }
                    } else if first_failure.is_none() {
                        first_failure = Some(c);
                    }
                }
            }
            let best = best.map(|mut b| {
                b.cost = Some(cost(model, &b, opts.cost));
                b
            });
            best.or(first_failure).unwrap_or_else(|| fail(Status::NoConvergence, None))
        }
    }
}

/// ValidPath and Cost for a given via pose.
fn evaluate_via(
    model: &RobotModel,
    order: Order,
    start: &Configuration,
    goal: &Configuration,
    via: &Configuration,
    opts: &ManeuverOptions,
) -> Candidate {
    let mut c =
        Candidate { order, status: Status::Valid, via: Some(*via), cost: None, min_margin: None, steps: 0 };
    match valid_path(model, order, start, via, goal, &opts.path) {
        Ok((m1, m2)) => {
            c.min_margin = Some(m1.min_margin.min(m2.min_margin));
            c.steps = m1.steps + m2.steps;
            let price = cost(model, &c, opts.cost);
            if price.is_finite() {
                c.cost = Some(price);
            } else {
                c.status = Status::Singular;
            }
        }
        Err(status) => c.status = status,
    }
    c
}

/// The two motions of a maneuver through `via`.
pub fn valid_path(
    model: &RobotModel,
    order: Order,
    start: &Configuration,
    via: &Configuration,
    goal: &Configuration,
    opts: &PathOptions,
) -> Result<(Motion, Motion), Status> {
    let locked_phi = |pair: LockedPair, c: &Configuration| pair.locked().map(|k| c.phi[k]);
    let first = Drive {
        pair: order.first,
        phi: locked_phi(order.first, start),
        from: start.lengths,
        to: via.lengths,
        start: start.pose,
        end: via.pose,
    };
    let m1 = drive(model, &first, opts)?;
    let second = Drive {
        pair: order.second,
        phi: locked_phi(order.second, via),
        from: via.lengths,
        to: goal.lengths,
        start: via.pose,
        end: goal.pose,
    };
    let m2 = drive(model, &second, opts)?;
    Ok((m1, m2))
}

/// The price of a valid candidate.
fn cost(model: &RobotModel, c: &Candidate, kind: CostKind) -> f64 {
    match kind {
        CostKind::Paper => paper_cost(model, c.order, &c.via.expect("valid candidates have a via pose").pose),
        CostKind::Path => 1.0 / c.min_margin.expect("valid candidates have a margin"),
    }
}

/// The paper's cost of a maneuver: `1/n` (eq. 25) at the via pose, the worse of the two locked pairs that
/// meet there (infinite where `n` is undefined).
pub fn paper_cost(model: &RobotModel, order: Order, via: &Pose) -> f64 {
    [order.first, order.second]
        .iter()
        .map(|p| singularity(model, via, *p).n.map_or(f64::INFINITY, |n| 1.0 / n))
        .fold(0.0, f64::max)
}
