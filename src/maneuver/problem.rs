//! One order's via-pose problem and its evaluation: ValidPath of the two motions through a via pose
//! (Algorithm 1), and the maneuver's price. What every via-pose search (`best`, `search`) calls.

use super::candidate::{Configuration, Outcome, Valid};
use super::options::{CostKind, ManeuverOptions};
use super::path::{Drive, Motion, PathOptions, drive};
use super::via::ViaTarget;
use super::{Order, Status};
use crate::kinematics::{LockedPair, Pose, paper_n};
use crate::model::RobotModel;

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
        let paper = paper_cost(model, order, &via.pose);
        let price = match self.opts.cost {
            CostKind::Paper => paper,
            CostKind::Path => 1.0 / min_margin,
        };
        if !price.is_finite() {
            return Err(Status::Singular);
        }
        let peaks = m1.peaks.merge(&m2.peaks);
        let steps = m1.steps + m2.steps;
        Ok(Valid { via: *via, cost: price, paper_cost: paper, min_margin, steps, peaks })
    }

    /// [`Self::evaluate`] as an outcome.
    pub fn outcome(&self, via: &Configuration) -> Outcome {
        self.evaluate(via).map_or_else(|status| Outcome::Failed { status, via: Some(*via) }, Outcome::Valid)
    }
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
    let [first, second] = motions(order, start, via, goal);
    let m1 = drive(model, &first, opts)?;
    let m2 = drive(model, &second, opts)?;
    Ok((m1, m2))
}

/// The two drives of a maneuver: lock `order.first` and drive to `via`, lock `order.second` and drive to
/// `goal`, each locked pair at the phi it has where it locks.
pub(super) fn motions(
    order: Order,
    start: &Configuration,
    via: &Configuration,
    goal: &Configuration,
) -> [Drive; 2] {
    let locked_phi = |pair: LockedPair, c: &Configuration| pair.locked().map(|k| c.phi[k]);
    [
        Drive {
            pair: order.first,
            phi: locked_phi(order.first, start),
            from: start.lengths,
            to: via.lengths,
            start: start.pose,
            end: via.pose,
        },
        Drive {
            pair: order.second,
            phi: locked_phi(order.second, via),
            from: via.lengths,
            to: goal.lengths,
            start: via.pose,
            end: goal.pose,
        },
    ]
}

/// The paper's cost of a maneuver: `1/n` (eq. 25) at the via pose, the worse of the two locked pairs that
/// meet there (infinite where `n` is undefined).
pub fn paper_cost(model: &RobotModel, order: Order, via: &Pose) -> f64 {
    [order.first, order.second]
        .iter()
        .map(|p| paper_n(model, via, *p).map_or(f64::INFINITY, |n| 1.0 / n))
        .fold(0.0, f64::max)
}
