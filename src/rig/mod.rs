//! Rigs: what the controller drives. A [`Rig`] reads the actuators and brakes and takes the controller's
//! [`RigOutput`]; the safety rules live in [`crate::controller`], not here. [`sim`] is the simulated rig;
//! [`maestro`] holds the Pololu Maestro servo card's wire format, rig file and serial driver (it knows wire
//! formats, channel maps and calibrations, not the safety policy).

pub mod maestro;
pub mod sim;

pub use crate::controller::{RigOutput, RigReading};

use crate::controller::Faults;
use crate::kinematics::FkFailure;
use std::time::Duration;

/// Why a rig could not be read or driven.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RigError {
    #[error("the simulated platform pose was lost: {failure}")]
    Tracking { failure: FkFailure },
    #[error("the actuators moved while {engaged} brakes were engaged (exactly two legs must be free)")]
    Jammed { engaged: usize },
    #[error("rig device error: {message}")]
    Device { message: String },
    #[error("the rig did not answer within {timeout_ms} ms")]
    Timeout { timeout_ms: u64 },
    #[error("the servo card reported errors: {errors}")]
    Card { errors: String },
    /// The link to the rig answers out of step (late, short, garbled or implausible replies): every brake
    /// is locked and nothing it says is trusted until it is back in step; the controller stays up.
    #[error("the link to the rig is out of step: {message}")]
    OutOfStep { message: String },
    /// The link to the rig is gone (port closed): the controller locks up and stops.
    #[error("lost the rig: {message}")]
    Lost { message: String },
}

impl RigError {
    /// The fault this error raises.
    pub fn fault_code(&self) -> Faults {
        match self {
            Self::Tracking { .. } => Faults::TRACKING,
            Self::Jammed { .. } => Faults::JAMMED,
            Self::Device { .. } | Self::Timeout { .. } => Faults::RIG_READ,
            Self::Card { .. } => Faults::CARD_ERROR,
            Self::OutOfStep { .. } => Faults::LINK,
            Self::Lost { .. } => Faults::RIG_LOST,
        }
    }

    /// Whether the controller must stop: nothing more can be sent to or heard from the rig.
    pub fn is_fatal(&self) -> bool {
        matches!(self, Self::Lost { .. })
    }
}

/// A rig the controller loop drives. `now` is the controller's clock (time since it started).
pub trait Rig {
    /// Reads lengths and brake states at `now`.
    fn read(&mut self, now: Duration) -> Result<RigReading, RigError>;
    /// Sends the actuator targets and brake outputs.
    fn apply(&mut self, now: Duration, out: &RigOutput) -> Result<(), RigError>;
    /// Best effort, never fails: lock every brake and hold the actuators where they are. Called on
    /// shutdown and after the rig failed.
    fn safe_stop(&mut self);
}
