//! The codes the controller reports: its mode, the fault bits and the refusal reasons. They are part of
//! the wire format (`docs/ipc.md`); the numbers never change meaning.

/// Controller mode (`State::mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Every brake locked, actuators still; waiting for a `SwitchPair`.
    Idle = 0,
    /// Exactly `pair` locked, the other two released; setpoints are followed.
    Running = 1,
    /// Brakes changing (a pair switch, or the locking of a Stop); setpoints are refused.
    Switching = 2,
    /// Like RUNNING, but the actuators stand where a Hold command stopped them.
    Hold = 3,
    /// Every brake locked, actuators held; only a Reset leaves this mode.
    Fault = 4,
}

impl Mode {
    /// The mode for a wire code.
    pub fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            0 => Self::Idle,
            1 => Self::Running,
            2 => Self::Switching,
            3 => Self::Hold,
            4 => Self::Fault,
            _ => return None,
        })
    }

    /// Upper-case name, as in the docs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Idle => "IDLE",
            Self::Running => "RUNNING",
            Self::Switching => "SWITCHING",
            Self::Hold => "HOLD",
            Self::Fault => "FAULT",
        }
    }
}

/// Bits of `State::faults`.
pub mod fault {
    /// No command for longer than the watchdog time while brakes were released.
    pub const WATCHDOG: u32 = 1 << 0;
    /// The rig could not be read (serial fault, device gone).
    pub const RIG_READ: u32 = 1 << 1;
    /// The rig refused or failed to take an output.
    pub const RIG_APPLY: u32 = 1 << 2;
    /// The simulated rig lost the platform pose (forward kinematics failed: singular or no convergence).
    pub const TRACKING: u32 = 1 << 3;
    /// The actuators moved while the structure was rigid (not exactly two legs free).
    pub const JAMMED: u32 = 1 << 4;
    /// A brake did not report engaged/released within its time-out.
    pub const BRAKE_TIMEOUT: u32 = 1 << 5;
    /// A measured length is further from its target than the following tolerance.
    pub const FOLLOWING: u32 = 1 << 6;
    /// The rig reported a length that is NaN, infinite or outside the stroke.
    pub const BAD_READING: u32 = 1 << 7;
    /// The servo card reported an error (serial or protocol error: it may have sent its outputs home).
    pub const CARD_ERROR: u32 = 1 << 8;
    /// The link to the rig is gone (port closed, card unplugged); the controller stops after publishing it.
    pub const RIG_LOST: u32 = 1 << 9;
    /// The serial link answered late, short, garbled or implausibly: every brake locked, no reading trusted
    /// until the link is back in step; Reset works once it is.
    pub const LINK: u32 = 1 << 10;

    /// Every bit with its short name, for messages and logs.
    pub const NAMED: [(u32, &str); 11] = [
        (WATCHDOG, "watchdog"),
        (RIG_READ, "rig read"),
        (RIG_APPLY, "rig apply"),
        (TRACKING, "tracking"),
        (JAMMED, "jammed"),
        (BRAKE_TIMEOUT, "brake time-out"),
        (FOLLOWING, "following"),
        (BAD_READING, "bad reading"),
        (CARD_ERROR, "servo card error"),
        (RIG_LOST, "rig lost"),
        (LINK, "serial link out of step"),
    ];

    /// The names of the bits set in `bits`.
    pub fn names(bits: u32) -> Vec<&'static str> {
        NAMED.iter().filter(|(bit, _)| bits & bit != 0).map(|(_, name)| *name).collect()
    }
}

/// Codes of `State::last_refusal`: why the latest refused command was refused.
pub mod refusal {
    pub const NONE: u32 = 0;
    /// A setpoint length is NaN or infinite.
    pub const NOT_FINITE: u32 = 1;
    /// A setpoint length lies outside its leg's stroke.
    pub const OUT_OF_STROKE: u32 = 2;
    /// A setpoint arrived while no pair was free to move (IDLE, SWITCHING, FAULT).
    pub const NOT_RUNNING: u32 = 3;
    /// `kind` is not one of the known codes.
    pub const UNKNOWN_KIND: u32 = 4;
    /// `pair` is not two different legs from 1 to 4.
    pub const BAD_PAIR: u32 = 5;
    /// A SwitchPair arrived in FAULT (reset first).
    pub const IN_FAULT: u32 = 6;
    /// Another sender owns the rig (`State::owner`): only Stop is taken from anyone else.
    pub const OWNED: u32 = 7;
    /// A Stop from another sender ended this sender's run: it must not go on (start again as a new sender).
    pub const STOPPED: u32 = 8;
    /// A Reset arrived while the controller was not in FAULT.
    pub const NOT_IN_FAULT: u32 = 9;
    /// The command carries no sender (`sender` 0).
    pub const NO_SENDER: u32 = 10;

    /// Every code with its short name, for messages and logs.
    pub const NAMED: [(u32, &str); 10] = [
        (NOT_FINITE, "length not finite"),
        (OUT_OF_STROKE, "length out of stroke"),
        (NOT_RUNNING, "no pair free to move (not RUNNING or HOLD)"),
        (UNKNOWN_KIND, "unknown command kind"),
        (BAD_PAIR, "bad pair"),
        (IN_FAULT, "in FAULT"),
        (OWNED, "another sender owns the rig"),
        (STOPPED, "this run was stopped"),
        (NOT_IN_FAULT, "not in FAULT"),
        (NO_SENDER, "no sender id"),
    ];

    /// The short name of a code (`"none"` for 0, `"unknown"` for a code this release does not know).
    pub fn name(code: u32) -> &'static str {
        if code == NONE {
            return "none";
        }
        NAMED.iter().find(|(c, _)| *c == code).map_or("unknown", |(_, n)| n)
    }
}
