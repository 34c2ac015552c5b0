//! rbrps: kinematics, maneuvers, roadmap planning, Rerun recordings and rig control for the 4-RbRPS
//! reconfigurable parallel robot (Grosch, Di Gregorio, López, Thomas).
//!
//! The pure core — [`model`] → [`kinematics`] → [`maneuver`] → [`roadmap`] → [`plan`], each depending only
//! on those before it — knows nothing about the command line, Rerun, iceoryx2 or serial ports; [`check`] sums a
//! model up from the roadmap's point of view (the `rbrps check` report). Around it:
//! [`rig`] (the servo card), [`viz`] (Rerun recordings), [`fsutil`] (atomic writes), and the `rbrps` binary
//! (src/cli), a thin adapter.

pub mod check;
pub mod controller;
pub mod executor;
pub mod fsutil;
pub mod ipc;
pub mod kinematics;
pub mod maneuver;
pub mod model;
pub mod plan;
pub mod realtime;
pub mod rig;
pub mod roadmap;
pub mod viz;
