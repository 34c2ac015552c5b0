//! The plan (SPEC §4): what the robot must do — lock steps and drive steps with the lengths to drive to and
//! the pose expected at the end — built from a roadmap route, its JSON form `rbrps-plan/1`, and the complete
//! check of a plan read from a file against the robot ([`Plan::validate`]).
//!
//! Knows maneuvers and routes; knows nothing of files on disk, the command line or the rig.

use crate::kinematics::{LockedPair, Pose};
use crate::maneuver::Configuration;
use crate::model::RobotModel;
use crate::roadmap::Route;
use serde::{Deserialize, Serialize};

mod validate;
pub use validate::{MAX_PLAN_SECONDS, MAX_STEP_SECONDS};

/// The `format` key of a plan file.
pub const FORMAT: &str = "rbrps-plan/1";

/// A configuration as written in the plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanConfiguration {
    pub pose: [f64; 6],
    pub lengths: [f64; 4],
    pub phi: [f64; 4],
}

impl From<&Configuration> for PlanConfiguration {
    fn from(c: &Configuration) -> Self {
        Self { pose: c.pose.to_array(), lengths: c.lengths, phi: c.phi }
    }
}

/// A drive step: the four lengths move linearly, together, to `lengths`; the platform should end at `pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Drive {
    pub lengths: [f64; 4],
    pub pose: [f64; 6],
    /// Seconds, at the actuator speed limit (the slowest leg sets it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
}

/// One step of a plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Step {
    /// Afterwards exactly these legs (1-based) are locked; the new ones lock before the old ones release.
    Lock {
        lock: [usize; 2],
    },
    Drive {
        drive: Drive,
    },
}

/// A plan file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub format: String,
    pub start: PlanConfiguration,
    pub goal: PlanConfiguration,
    pub steps: Vec<Step>,
    pub cost: f64,
    /// Sum of the drive durations (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// What the plan costs (SPEC §4 `summary`); absent in plans written by other programs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub summary: Option<Summary>,
    /// [`RobotModel::hash`] of the robot the plan was made for (an extra key of SPEC §4; plans without it
    /// are accepted for any robot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_hash: Option<String>,
}

/// What a plan costs, as the person at the rig judges it (SPEC §4 `summary`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The objective the plan was chosen by: `paper`, `time`, `switches`, `margin` or `safe` (the default).
    pub objective: String,
    pub maneuvers: usize,
    /// Lock steps after the first (the first only releases two brakes of the four locked at the start).
    pub pair_switches: usize,
    /// Seconds of driving at the actuator speed limits.
    pub drive_time: f64,
    /// Seconds of lock steps (settle, engage, release) at the timing the plan was made for.
    pub switch_time: f64,
    /// `drive_time + switch_time`.
    pub duration: f64,
    /// Smallest `inv_cond` along the whole plan.
    pub min_margin: f64,
    /// Sum of the paper's `1/n` over the maneuvers.
    pub paper_cost: f64,
    /// The margin floor the plan was held to (`safe`, `margin`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_floor: Option<f64>,
    /// False when no plan kept `safe`'s floor and the one with the largest margin was taken instead.
    #[serde(default = "yes")]
    pub floor_met: bool,
}

fn yes() -> bool {
    true
}

impl Summary {
    fn of(route: &Route) -> Self {
        let t = route.tally();
        Self {
            objective: route.objective.name().into(),
            maneuvers: t.maneuvers,
            pair_switches: t.pair_switches(),
            drive_time: t.drive_time,
            switch_time: t.switch_time,
            duration: t.duration(),
            min_margin: t.min_margin,
            paper_cost: route.paper_cost(),
            margin_floor: route.margin_floor,
            floor_met: route.floor_met,
        }
    }
}

/// Why a plan file cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("not a plan file: {0}")]
    Corrupt(String),
    #[error("format '{0}' is not {FORMAT}")]
    Foreign(String),
    #[error("step {step}: {problem}")]
    BadStep { step: usize, problem: String },
    #[error("start: {0}")]
    BadStart(String),
    #[error("{0}")]
    BadPlan(String),
}

impl Plan {
    /// The plan that drives `route` (start = its first pose, goal = its last).
    pub fn from_route(model: &RobotModel, start: &Pose, goal: &Pose, route: &Route) -> Self {
        let start_c = Configuration::at(model, start);
        let goal_c = Configuration::at(model, goal);
        let mut steps = Vec::new();
        let mut locked: Option<LockedPair> = None;
        let mut lengths = start_c.lengths;
        let mut total = 0.0;
        let mut drive_to =
            |steps: &mut Vec<Step>, pair: LockedPair, pose: &Pose, locked: &mut Option<LockedPair>| {
                if *locked != Some(pair) {
                    steps.push(Step::Lock { lock: pair.one_based() });
                    *locked = Some(pair);
                }
                let c = Configuration::at(model, pose);
                let d = model.drive_duration(&lengths, &c.lengths);
                total += d;
                lengths = c.lengths;
                steps.push(Step::Drive {
                    drive: Drive { lengths: c.lengths, pose: pose.to_array(), duration: Some(d) },
                });
            };
        for leg in &route.legs {
            drive_to(&mut steps, leg.order.first, &leg.via, &mut locked);
            drive_to(&mut steps, leg.order.second, &leg.to, &mut locked);
        }
        Self {
            format: FORMAT.into(),
            start: (&start_c).into(),
            goal: (&goal_c).into(),
            steps,
            cost: route.cost,
            duration: Some(total),
            summary: Some(Summary::of(route)),
            model_hash: Some(model.hash()),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain data serialises")
    }

    /// Parses and checks a plan: format, finite numbers, valid locked pairs.
    pub fn from_json(text: &str) -> Result<Self, PlanError> {
        let probe: serde_json::Value =
            serde_json::from_str(text).map_err(|e| PlanError::Corrupt(e.to_string()))?;
        let format = probe.get("format").and_then(|f| f.as_str()).unwrap_or("(none)");
        if format != FORMAT {
            return Err(PlanError::Foreign(format.into()));
        }
        let plan: Plan = serde_json::from_value(probe).map_err(|e| PlanError::Corrupt(e.to_string()))?;
        for (k, s) in plan.steps.iter().enumerate() {
            let bad = |p: &str| PlanError::BadStep { step: k + 1, problem: p.into() };
            match s {
                Step::Lock { lock } => {
                    if !(1..=4).contains(&lock[0]) || !(1..=4).contains(&lock[1]) || lock[0] == lock[1] {
                        return Err(bad("lock needs two different legs from 1 to 4"));
                    }
                }
                Step::Drive { drive } => {
                    if drive.lengths.iter().chain(&drive.pose).any(|v| !v.is_finite()) {
                        return Err(bad("drive has a value that is not a finite number"));
                    }
                }
            }
        }
        Ok(plan)
    }
}
