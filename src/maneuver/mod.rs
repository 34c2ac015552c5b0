//! Maneuvers (paper §III): with four actuators the platform reaches a 6-DoF pose through a via pose — lock
//! `i,j`, drive the lengths to the via pose, lock `k,l`, release `i,j`, drive to the goal (Fig. 3).
//!
//! The via poses of an order form a 2-D family (every height times a curve); the default search treats the
//! joint limits at the via pose as part of the problem and moves within the family to the nearest via pose
//! within them (module `search`).
//!
//! This module knows the kinematics and nothing else: no roadmap, no files, no command line, no rig.

mod best;
mod candidate;
mod curve;
mod heights;
mod lowest;
mod names;
mod options;
mod order;
mod path;
mod payload;
mod problem;
mod report;
mod search;
mod status;
mod via;

pub use best::{Maneuver, best_via_pose, candidate};
pub use candidate::{Candidate, Configuration, Heights, Outcome, Searched, Valid};
pub use names::{ManeuverOptionsError, Named};
pub use options::{CostKind, ManeuverOptions, ViaSearch};
pub use order::Order;
pub use path::{Drive, Motion, PathOptions, Visit, drive, drive_visiting, margin};
pub use payload::maneuver_payload;
pub use problem::{paper_cost, valid_path};
pub use report::{CandidateReport, ManeuverReport, NoValidManeuver, SearchReport};
pub use status::Status;
pub use via::{ViaMethod, ViaTarget, via_family, via_pose, via_pose_lm, via_pose_newton, via_pose_robust};
