//! Rigs: what the controller drives. A [`Rig`] reads the actuators and brakes and takes the controller's
//! [`RigOutput`]; the safety rules live in [`crate::controller`], not here. [`sim`] is the simulated rig;
//! [`maestro`] holds the Pololu Maestro servo card's wire format, rig file and serial driver (it knows wire
//! formats, channel maps and calibrations, not the safety policy); [`tracked`] adds a pose to a rig that
//! measures only lengths.

pub mod maestro;
pub mod sim;
pub mod tracked;

pub use crate::controller::{RigOutput, RigReading};

use crate::controller::Faults;
use crate::kinematics::FkFailure;
use std::time::Duration;

/// Why a rig could not be read or driven.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RigError {
    /// The simulated rig lost the platform: forward kinematics could not follow the lengths from the last
    /// pose. Latches.
    #[error("the simulated platform pose was lost: {failure}")]
    Tracking {
        /// Why the tracker gave up.
        failure: FkFailure,
    },
    /// The simulated actuators moved while not exactly two legs were free (the structure was rigid).
    /// Latches.
    #[error("the actuators moved while {engaged} brakes were engaged (exactly two legs must be free)")]
    Jammed {
        /// How many brakes were engaged.
        engaged: usize,
    },
    /// Any other failure of the device: for the Maestro, a command that could not be encoded, a length or
    /// reading the calibration refuses, or a query while another was pending.
    #[error("rig device error: {message}")]
    Device {
        /// The device's message.
        message: String,
    },
    /// The rig did not answer in time. No rig here raises it: a silent Maestro is
    /// [`RigError::OutOfStep`].
    #[error("the rig did not answer within {timeout_ms} ms")]
    Timeout {
        /// The time-out, milliseconds.
        timeout_ms: u64,
    },
    /// The Maestro's error register had bits set while running (a serial or protocol error can mean the
    /// card sent its outputs home).
    #[error("the servo card reported errors: {errors}")]
    Card {
        /// The register, in hex and by the bits' names.
        errors: String,
    },
    /// The link to the rig answers out of step (late, short, garbled or implausible replies): every brake
    /// is locked and nothing it says is trusted until it is back in step; the controller stays up.
    #[error("the link to the rig is out of step: {message}")]
    OutOfStep {
        /// What put it out of step, or why it is not back yet.
        message: String,
    },
    /// The link to the rig is gone (port closed): the controller locks up and stops.
    #[error("lost the rig: {message}")]
    Lost {
        /// Why: the port's error, or the fault stop that switched actuator pulses off.
        message: String,
    },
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
