//! Maneuvers (paper §III): with four actuators the platform reaches a 6-DoF pose through a via pose — lock
//! `i,j`, drive the lengths to the via pose, lock `k,l`, release `i,j`, drive to the goal (Fig. 3).
//!
//! This module knows the kinematics and nothing else: no roadmap, no files, no command line, no rig.

mod best;
mod order;
mod path;
mod status;
mod via;

pub use best::{
    Candidate, Configuration, CostKind, Maneuver, ManeuverOptions, ViaSearch, best_via_pose, candidate,
    paper_cost, valid_path,
};
pub use order::Order;
pub use path::{Drive, Motion, PathOptions, drive, margin};
pub use status::Status;
pub use via::{ViaMethod, ViaTarget, via_family, via_pose, via_pose_lm, via_pose_newton};
