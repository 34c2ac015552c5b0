//! The inter-process link of SPEC §5 over iceoryx2 (pinned `=0.10.0`): the payloads both sides use
//! ([`payload`]), the service names and settings ([`services`]), isolated configurations for tests
//! ([`config`]) and the controller process loop ([`controller_loop`]). `docs/ipc.md` documents the wire
//! format for clients in other languages.
//!
//! This module knows iceoryx2 and the clock; it knows nothing of the safety rules (those are
//! [`crate::controller`]'s) nor of the hardware (a [`crate::rig::Rig`] is handed in).

pub mod config;
pub mod controller_loop;
pub mod payload;
pub mod services;

pub use config::{IpcSettings, isolated_settings};
pub use payload::{Command, CommandKind, State};

/// Why the link could not be set up or used. iceoryx2's own errors are kept as text: their types
/// differ per call and per release.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IpcError {
    #[error("iceoryx2: cannot {action}: {message}")]
    /// An iceoryx2 call failed (`action` says which; the message is iceoryx2's).
    Iceoryx {
        /// What rbrps was doing ("publish the state", …).
        action: &'static str,
        /// iceoryx2's error.
        message: String,
    },
    #[error("invalid iceoryx2 {what} '{value}': {message}")]
    /// An iceoryx2 setting (prefix, root, rig name) is not valid.
    Setting {
        /// Which setting.
        what: &'static str,
        /// The value given.
        value: String,
        /// Why iceoryx2 refused it.
        message: String,
    },
    #[error("interrupted by a signal")]
    /// SIGINT or SIGTERM arrived during a wait.
    Interrupted,
    #[error("the rig failed at start-up: {message}")]
    /// The rig could not be started (port, rig file, card).
    Rig {
        /// What failed.
        message: String,
    },
}

/// Maps any iceoryx2 error into [`IpcError::Iceoryx`].
pub(crate) trait IoxResult<T> {
    fn iox(self, action: &'static str) -> Result<T, IpcError>;
}

impl<T, E: std::fmt::Debug> IoxResult<T> for Result<T, E> {
    fn iox(self, action: &'static str) -> Result<T, IpcError> {
        self.map_err(|e| IpcError::Iceoryx { action, message: format!("{e:?}") })
    }
}
