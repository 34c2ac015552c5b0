//! A route: the chain of maneuvers a query chose, each in the direction it is driven, with what it costs
//! and how it was chosen. Shared by the search, the shortcut pass and the re-check (so none of them imports
//! another), and by the plan built from it.
//!
//! Knows maneuvers and their prices; nothing of graphs, files, the command line or the rig.

use super::objective::{LegCost, Objective, SwitchTiming, Tally};
use crate::kinematics::{Load, Pose};
use crate::maneuver::{Candidate, Configuration, Order, Valid};
use crate::model::RobotModel;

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
    /// The largest use of an actuator's rating along both motions, under the load it was checked for (0
    /// when no actuator is rated).
    pub force_use: f64,
    /// The largest use of a locked brake's rating along both motions (0 when no brake is rated).
    pub brake_use: f64,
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
        c.valid().map(|valid| Self::of_valid(model, from, to, c.order, valid))
    }

    /// The maneuver of order `order` that `valid` found from `from` to `to`: its price from the model.
    pub fn of_valid(
        model: &RobotModel,
        from: &Configuration,
        to: &Configuration,
        order: Order,
        valid: &Valid,
    ) -> Self {
        let via = valid.via;
        let uses = valid.peaks.uses(model);
        Self {
            from: from.pose,
            order,
            via: via.pose,
            to: to.pose,
            cost: valid.cost,
            paper_cost: valid.paper_cost.min(UNDEFINED_COST),
            margin: valid.min_margin,
            drive_time: model.drive_duration(&from.lengths, &via.lengths)
                + model.drive_duration(&via.lengths, &to.lengths),
            force_use: uses.force.unwrap_or(0.0),
            brake_use: uses.brake.unwrap_or(0.0),
        }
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
        LegCost {
            order: self.order,
            cost: self.cost,
            margin: self.margin,
            drive_time: self.drive_time,
            peak_use: self.force_use.max(self.brake_use),
        }
    }
}

/// What the simplification did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimplifyReport {
    /// Shortcuts evaluated (each: the six orders between two configurations).
    pub evaluated: usize,
    /// Runs of the route replaced by one maneuver.
    pub replaced: usize,
    /// Maneuvers before and after.
    pub maneuvers_before: usize,
    /// Maneuvers after the shortcut pass.
    pub maneuvers_after: usize,
    /// True when the budget ran out before no shortcut improved the route.
    pub budget_spent: bool,
}

/// A route from the start to the goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// The maneuvers, in the order driven (none when the start is the goal).
    pub legs: Vec<RouteLeg>,
    /// The objective's headline value ([`super::headline`]: the paper's sum for `paper`, pair switches for
    /// `switches`, the duration otherwise).
    pub cost: f64,
    /// The objective the route was chosen by.
    pub objective: Objective,
    /// The margin floor that was asked for (`Safe`: `min_margin`; `None` for the other objectives).
    pub margin_floor: Option<f64>,
    /// The bottleneck margin the search held the route to where it is not the floor asked for: for
    /// `Margin`, and for `Safe` when no route kept its floor, the largest smallest margin any route through
    /// the roadmap keeps.
    pub margin_achieved: Option<f64>,
    /// False when `Safe` found no route above its floor and fell back to the widest margin.
    pub floor_met: bool,
    /// The lock-step timing the route was priced with.
    pub timing: SwitchTiming,
    /// The load its maneuvers were checked for (`QueryOptions::maneuver.path.load`).
    pub load: Load,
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
