//! BestViaPose (Algorithm 1): the six orders, each with its status; the valid one with the lowest cost wins.
//! Which via pose an order gets is [`ViaSearch`]'s choice: the nearest within the limits (default, module
//! `search`), the solver's first one alone, or the family search for the largest path margin.

use super::candidate::{Candidate, Configuration, Heights, Outcome, Searched, Valid};
use super::path::{Drive, Motion, PathOptions, drive};
use super::search::within_limits;
use super::via::{SEEDS, ViaMethod, ViaTarget, via_family, via_pose_newton, via_pose_robust};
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
    /// The first via pose of `method`; where it (at any height) or its path breaks a limit, the nearest
    /// points of its family that are within every limit (module `search`). With `ViaMethod::Paper` the same
    /// as `Local`: the paper's method stays the reference.
    #[default]
    WithinLimits,
    /// The first via pose of `method` alone (the paper's Candidate; rbrps's default before the limits were
    /// part of the via-pose problem, kept for comparison).
    Local,
    /// Beyond the paper: search the 2-D family of via poses (the robust solver's distinct solutions, each
    /// at several heights) for the valid one with the largest path margin.
    Family,
}

/// All settings of maneuver evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ManeuverOptions {
    /// How the via equations are solved: Newton from the start (the paper), or the robust multi-seed solver.
    pub via: ViaMethod,
    /// How much of the via family is searched for a valid via pose.
    pub search: ViaSearch,
    /// What a valid maneuver costs, to choose the best of the six.
    pub cost: CostKind,
    /// How each motion is checked (ValidPath: limits, collisions, singularity margin, tracking).
    pub path: PathOptions,
}

/// All six candidates and the best.
#[derive(Debug, Clone, PartialEq)]
pub struct Maneuver {
    /// The six candidates, in the order of [`Order::ALL`].
    pub candidates: [Candidate; 6],
    /// Index into `candidates` of the valid candidate with the lowest cost.
    pub best: Option<usize>,
}

impl Maneuver {
    /// The best order and its maneuver.
    pub fn best(&self) -> Option<(Order, &Valid)> {
        let c = &self.candidates[self.best?];
        c.valid().map(|v| (c.order, v))
    }
}

/// Evaluates the six orders from `start` to `goal` and picks the best (Algorithm 1).
///
/// ```
/// use rbrps::kinematics::Pose;
/// use rbrps::maneuver::{Configuration, ManeuverOptions, best_via_pose};
/// use rbrps::model::RobotModel;
/// let model = RobotModel::builtin();
/// let start = Configuration::at(&model, &model.home);
/// let goal = Configuration::at(&model, &Pose::from_array([0.03, 0.025, 0.302, -0.02, 0.03, 0.04]));
/// let m = best_via_pose(&model, &start, &goal, &ManeuverOptions::default());
/// assert_eq!(m.candidates.len(), 6);
/// let (order, valid) = m.best().expect("one maneuver does it");
/// println!("lock {} first, switch at the via pose {:?}", order, valid.via.pose.to_array());
/// ```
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
        .filter_map(|(i, c)| c.valid().map(|v| (i, v.cost)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i);
    Maneuver { candidates, best }
}

/// Evaluates one order: its via pose by `opts.via` and `opts.search`, ValidPath and the cost.
pub fn candidate(
    model: &RobotModel,
    order: Order,
    start: &Configuration,
    goal: &Configuration,
    opts: &ManeuverOptions,
) -> Candidate {
    let target = ViaTarget::new(&order, &start.phi, &goal.phi);
    let p = Problem { model, order, start, goal, target, opts };
    let (outcome, search) = match (opts.search, opts.via) {
        (ViaSearch::Family, _) => family(&p),
        (ViaSearch::WithinLimits, ViaMethod::Robust) => within_limits(&p),
        (ViaSearch::Local, _) | (ViaSearch::WithinLimits, ViaMethod::Paper) => first_only(&p),
    };
    Candidate { order, outcome, search }
}

/// One order's via-pose problem: what every search needs.
pub(super) struct Problem<'a> {
    pub model: &'a RobotModel,
    pub order: Order,
    pub start: &'a Configuration,
    pub goal: &'a Configuration,
    pub target: ViaTarget,
    pub opts: &'a ManeuverOptions,
}

impl Problem<'_> {
    /// ValidPath and Cost through `via`.
    pub fn evaluate(&self, via: &Configuration) -> Result<Valid, Status> {
        let (model, order) = (self.model, self.order);
        let (m1, m2) = valid_path(model, order, self.start, via, self.goal, &self.opts.path)?;
        let min_margin = m1.min_margin.min(m2.min_margin);
        let price = cost(model, order, &via.pose, min_margin, self.opts.cost);
        if !price.is_finite() {
            return Err(Status::Singular);
        }
        Ok(Valid { via: *via, cost: price, min_margin, steps: m1.steps + m2.steps })
    }

    /// [`Self::evaluate`] as an outcome.
    fn outcome(&self, via: &Configuration) -> Outcome {
        self.evaluate(via).map_or_else(|status| Outcome::Failed { status, via: Some(*via) }, Outcome::Valid)
    }
}

/// The solver's first via pose alone (the paper's Candidate, or its robust version).
fn first_only(p: &Problem) -> (Outcome, Searched) {
    let (via, seeds) = match p.opts.via {
        ViaMethod::Paper => (via_pose_newton(p.model, &p.start.pose, &p.target), 1),
        ViaMethod::Robust => via_pose_robust(p.model, &p.start.pose, &p.target),
    };
    let mut search = Searched::first(seeds, via.is_some());
    let outcome = match via {
        None => Outcome::Failed { status: Status::NoConvergence, via: None },
        Some(via) => {
            search.paths = 1;
            p.outcome(&Configuration::at(p.model, &via))
        }
    };
    (outcome, search)
}

/// Heights tried around each solution by the family search (metres).
const FAMILY_HEIGHTS: [f64; 5] = [0.0, -0.01, 0.01, -0.02, 0.02];

/// The family search: every distinct solution of the robust seeds at five heights; the valid one with the
/// largest path margin.
fn family(p: &Problem) -> (Outcome, Searched) {
    let solutions = via_family(p.model, &p.start.pose, &p.target);
    let mut search = Searched { heights: Heights::Offsets(&FAMILY_HEIGHTS), ..Searched::first(SEEDS, false) };
    let mut best: Option<Valid> = None;
    let mut first_failure: Option<Outcome> = None;
    for via in solutions {
        for dz in FAMILY_HEIGHTS {
            let mut pose = via;
            pose.translation.z += dz;
            let c = Configuration::at(p.model, &pose);
            search.points += 1;
            search.paths += 1;
            search.within_limits += usize::from(inverse_position(p.model, &pose).within_limits());
            match p.outcome(&c) {
                Outcome::Valid(v) => {
                    if best.is_none_or(|b| v.min_margin > b.min_margin) {
                        best = Some(v);
                    }
                }
                failed => {
                    first_failure.get_or_insert(failed);
                }
            }
        }
    }
    let outcome = best
        .map(Outcome::Valid)
        .or(first_failure)
        .unwrap_or(Outcome::Failed { status: Status::NoConvergence, via: None });
    (outcome, search)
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

/// The price of a valid maneuver through `via` with the smallest margin `min_margin` along its path.
fn cost(model: &RobotModel, order: Order, via: &Pose, min_margin: f64, kind: CostKind) -> f64 {
    match kind {
        CostKind::Paper => paper_cost(model, order, via),
        CostKind::Path => 1.0 / min_margin,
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
