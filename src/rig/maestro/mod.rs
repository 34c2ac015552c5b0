//! The Pololu Maestro USB servo card (SPEC §6): the wire protocol ([`protocol`]), the rig file that maps the
//! robot onto the card's channels ([`rigfile`]), a driver over any byte port ([`driver`]) and the card's
//! setup for the controller process ([`setup`]).
//!
//! Everything here is in the card's terms (channels, quarter-microsecond targets) or converts to them at one
//! place ([`rigfile::RigFile`]'s calibration); leg lengths in metres stop at that boundary.

pub mod driver;
pub mod protocol;
pub mod rig;
pub mod rigfile;
pub mod setup;
pub mod watch;

pub use driver::{
    ActuatorHold, Answer, Maestro, MaestroError, Port, Query, Resync, ShutdownReport, StartupReport,
};
pub use protocol::{Command, MaestroErrors, Protocol, ProtocolError, Pulse};
pub use rig::{MaestroRig, safety_within, switch_timing};
pub use rigfile::{BrakeState, CalibrationError, RigFile, RigFileError, RigFileErrorKind};
