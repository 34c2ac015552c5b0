//! A plan as text (`rbrps plan` without `--json`): its steps one per line, then its summary, and the default
//! goal of a plan between two poses.

use super::{Plan, Step};
use crate::model::RobotModel;
use crate::text::list;
use std::fmt::Write;

/// The default goal of a plan, as an offset from the model's home pose (the default start, where a fresh
/// controller starts): `0.03,0.025,0.302,-0.02,0.03,0.04` for the built-in robot.
pub const DEFAULT_GOAL_OFFSET: [f64; 6] = [0.03, 0.025, 0.002, -0.02, 0.03, 0.04];

/// The default goal of a plan for `model`, `x,y,z,roll,pitch,yaw`: home + [`DEFAULT_GOAL_OFFSET`].
pub fn default_goal(model: &RobotModel) -> [f64; 6] {
    let home = model.home.to_array();
    std::array::from_fn(|k| home[k] + DEFAULT_GOAL_OFFSET[k])
}

/// A step in a few words: `lock legs 1,2`, `drive lengths to 0.31 0.32 0.30 0.31 m`.
impl std::fmt::Display for Step {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Step::Lock { lock } => write!(f, "lock legs {lock}"),
            Step::Drive { drive } => write!(f, "drive lengths to {} m", list(&drive.lengths, 4)),
        }
    }
}

impl Plan {
    /// The plan as lines of text: where it goes, each step, and the summary's totals and peaks.
    pub fn describe(&self, model: &RobotModel) -> String {
        let mut s = String::new();
        let (from, to) = (self.start.pose.to_array(), self.goal.pose.to_array());
        let _ = writeln!(s, "plan from {} to {}", list(&from, 3), list(&to, 3));
        for (k, step) in self.steps().iter().enumerate() {
            let _ = match step {
                Step::Lock { .. } => writeln!(s, "{:>3}. {step} (release the others)", k + 1),
                Step::Drive { drive } => writeln!(
                    s,
                    "{:>3}. {step}{} → pose {}",
                    k + 1,
                    drive.duration.map_or(String::new(), |d| format!(" ({d:.2} s)")),
                    list(&drive.pose.to_array(), 4)
                ),
            };
        }
        self.describe_summary(model, &mut s);
        s
    }

    /// The summary's line, and the forces' when the plan carries them.
    fn describe_summary(&self, model: &RobotModel, s: &mut String) {
        let Some(m) = &self.summary else { return };
        let drive_time = self.drive_time(model);
        let _ = writeln!(
            s,
            "{} maneuver{}, {} pair switch{}, {:.1} s ({:.1} s driving + {:.2} s switching), smallest margin \
             {:.3}, paper cost {:.4} (objective {})",
            m.maneuvers,
            if m.maneuvers == 1 { "" } else { "s" },
            m.pair_switches,
            if m.pair_switches == 1 { "" } else { "es" },
            drive_time + m.switch_time,
            drive_time,
            m.switch_time,
            m.min_margin,
            m.paper_cost,
            m.objective
        );
        let Some(f) = &m.forces else { return };
        let pct =
            |u: Option<f64>| u.map_or("unrated".to_string(), |u| format!("{:.0}% of its rating", 100.0 * u));
        let _ = writeln!(
            s,
            "carrying {}: peak actuator force {:.2} N ({}), peak brake torque {:.3} N·m ({})",
            f.load,
            f.peak_force,
            pct(f.peak_force_use),
            f.peak_brake_torque,
            pct(f.peak_brake_use)
        );
    }
}
