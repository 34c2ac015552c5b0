//! The Maestro driver: commands and queries over a byte port (a serial port, or a pseudo-terminal in the
//! tests), the link's state, and the start-up and shutdown sequences of SPEC §6.
//!
//! What the card can and cannot know:
//! - Get Position reports the pulse the card is *sending*, ramped by Set Speed — not where the actuator
//!   physically is. A linear servo trails its pulse, or stalls under load, and the card never hears of it.
//! - Get Moving State only says whether a speed-limited ramp has finished (and is always 0 without a speed
//!   limit). The end of the ramp is not the end of the motion.
//! - So "the actuators stand still", which the controller needs before any brake changes, must come from
//!   waiting out the remaining travel at the actuator's real speed plus a margin
//!   ([`RigFile::travel_time`](super::rigfile::RigFile::travel_time)), or from the feedback channels when
//!   the rig file declares them ([`Maestro::read_feedback_lengths`]).
//! - A channel that the card is not driving (after power-up with home mode "Off", or after target 0)
//!   reports position 0: the actuator is wherever it was left, unknown to the card.
//!
//! # The link: in step or unverified
//!
//! Replies carry no tag: a reply is taken for the answer to the oldest unanswered query. One late, lost,
//! doubled or stray byte and every later reply is read as the answer to another question — a pulse of one
//! leg taken for another's, and then sent back to the card as a "hold". So the driver keeps a link state:
//! - **In step**: every reply so far came whole, within its time-out, with nothing extra, and plausible.
//! - **Unverified**, after any time-out, short or malformed reply, bytes nobody asked for, a reply that is
//!   not plausible ([`super::watch`]: outside the channel's range, a brake at neither level, a pulse off
//!   the ramp of the targets sent), or an I/O error. While unverified the driver hands out no reading
//!   ([`MaestroError::OutOfStep`], never a stale value) and sends only commands that are safe whatever the
//!   card's state: brake outputs low, and — where the rig file says pulses off stop its actuators — target 0
//!   on an actuator channel. Anything else is refused unsent.
//! - **Back in step** only by a resynchronisation ([`Maestro::resync`], one non-blocking step per call):
//!   *drain* — read and discard until the line has been quiet for one reply time-out, then clear the input
//!   buffer (never the output buffer: a brake command may still be in it) —, then a *probe*: brake outputs
//!   low, Get Errors, Get Position of every brake channel, whose reply is known to the byte (2 bytes of
//!   error register with only documented bits, then each brake's low level) and must be exactly that long,
//!   with nothing more arriving until one reply time-out after the probe went out. Any other outcome drains
//!   again. Reopening the port (a new [`Maestro`]) starts in step too: opening clears both buffers.
//!
//! Waits are bounded: a reply is waited for at most one reply time-out from its query's sending (not per
//! byte), writes never wait for the card to take the bytes (no `tcdrain`, which has no time-out), and a
//! resynchronisation never blocks. The rig sends its query with [`Maestro::begin`] and collects the reply a
//! cycle later with [`Maestro::wait`], so a healthy card costs the loop no round trip at all.
//!
//! The driver knows the wire, the rig file's channel map and what its own commands allow the card's
//! channels to be; it enforces no rule of the controller's (how many brakes, when they may change).
//!
//! Failures are values, never panics: a silent card is [`MaestroError::Timeout`], a port that went away is
//! [`MaestroError::Disconnected`].

use super::protocol::{
    Command, MAX_U14, MaestroErrors, Protocol, ProtocolError, Pulse, decode_errors, decode_moving_state,
};
use super::rigfile::{CalibrationError, RigFile};
use super::watch::{Implausible, MAX_INPUT, Role, Watch};
use std::io::{self, Read, Write};
use std::time::{Duration, Instant};
use thiserror::Error;

/// The error bits the card documents; a register with others set is not a Get Errors reply.
const DOCUMENTED_ERRORS: u16 = 0x01FF;

/// What the driver needs of a port besides reading and writing.
pub trait Port: Read + Write {
    /// Bytes received and not yet read (never blocks).
    fn bytes_waiting(&mut self) -> io::Result<usize>;
    /// How long a read waits for its first byte (and a write for room).
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()>;
    /// Discards the bytes received and not yet read.
    fn discard_input(&mut self) -> io::Result<()>;
}

impl Port for Box<dyn serialport::SerialPort> {
    fn bytes_waiting(&mut self) -> io::Result<usize> {
        // FIONREAD fails only on a tty that hung up (EIO; serialport's error has lost the errno).
        let gone = |e: serialport::Error| io::Error::new(io::ErrorKind::BrokenPipe, e.description);
        Ok(self.bytes_to_read().map_err(gone)? as usize)
    }

    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        Ok(serialport::SerialPort::set_timeout(self.as_mut(), timeout)?)
    }

    fn discard_input(&mut self) -> io::Result<()> {
        Ok(self.clear(serialport::ClearBuffer::Input)?)
    }
}

/// What went wrong talking to the card.
#[derive(Debug, Error)]
pub enum MaestroError {
    /// Opening: the serial port's path does not exist.
    #[error("serial port {path} does not exist ({message}); is the Maestro plugged in?")]
    NoSuchDevice {
        /// The port's path.
        path: String,
        /// The serial library's message.
        message: String,
    },
    /// Opening: another program holds the port (exclusive mode or a lock).
    #[error("serial port {path} is busy (another program has it open): {message}")]
    Busy {
        /// The port's path.
        path: String,
        /// The serial library's message.
        message: String,
    },
    /// Opening: the user may not open the port.
    #[error("no permission to open serial port {path} ({message}); is the user in the dialout group?")]
    PermissionDenied {
        /// The port's path.
        path: String,
        /// The serial library's message.
        message: String,
    },
    /// Opening failed otherwise (or the port's buffers could not be cleared).
    #[error("cannot open serial port {path}: {message}")]
    Open {
        /// The port's path.
        path: String,
        /// The serial library's message.
        message: String,
    },
    /// The card did not take a command's bytes in time, or its reply was not whole one reply time-out
    /// after the query went out. Breaks the step.
    #[error(
        "the Maestro did not take or answer {command} within {timeout:?} (reply: {received} of {expected} bytes)"
    )]
    Timeout {
        /// The command's name ([`Command::name`]), or the probe's.
        command: &'static str,
        /// The time-out that ran out: the reply time-out (1 ms for a write while the link is unverified).
        timeout: Duration,
        /// Bytes of the reply that had arrived (0 when a port call itself timed out, as a write does).
        received: usize,
        /// Bytes the reply has (0 when a port call itself timed out).
        expected: usize,
    },
    /// The port is gone: end of file, a broken pipe, or an error a vanished tty or USB device gives. Nothing
    /// can be sent or heard on it again.
    #[error("the serial port closed during {command} ({message}); was the Maestro unplugged?")]
    Disconnected {
        /// What was being done (a command's name, `a drain`, the probe).
        command: &'static str,
        /// The OS's message.
        message: String,
    },
    /// Any other I/O error on the port; treated as a disconnection.
    #[error("serial I/O error during {command}: {message}")]
    Io {
        /// What was being done.
        command: &'static str,
        /// The OS's message.
        message: String,
    },
    /// The card's error register had bits set while the rig was running ([`super::MaestroRig`] raises it;
    /// the driver only reads the register).
    #[error("the Maestro reported errors: {errors}")]
    CardErrors {
        /// The register as read (the read cleared it on the card).
        errors: MaestroErrors,
    },
    /// Refused unsent: the link is unverified and the command is not one that is safe whatever the card's
    /// state (or [`Maestro::wait`] was called with no query out).
    #[error("{command} not sent: the serial link is out of step ({cause}) until it is resynchronised")]
    OutOfStep {
        /// The command refused.
        command: &'static str,
        /// Why the link is unverified.
        cause: String,
    },
    /// A whole reply that cannot be the card's ([`super::watch`]). Breaks the step.
    #[error("implausible reply to {command}{}: {reason}", channel.map_or(String::new(), |c| format!(" of channel {c}")))]
    Implausible {
        /// The query's name, or the probe's.
        command: &'static str,
        /// The channel asked about (`None` for Get Errors).
        channel: Option<u8>,
        /// What makes it implausible.
        reason: Implausible,
    },
    /// Bytes arrived that no query asked for (before a query, after a reply or the probe's reply), or the
    /// line was never quiet during a start-up drain. Breaks the step.
    #[error("{bytes} bytes arrived {when} that nobody asked for")]
    Unsolicited {
        /// How many bytes (at least; 0 for a line that was never quiet).
        bytes: usize,
        /// When they arrived, for the message.
        when: &'static str,
    },
    /// [`Maestro::begin`] while another query still waits for its reply; nothing was sent.
    #[error("{command} asked while another query waits for its reply")]
    QueryPending {
        /// The query refused.
        command: &'static str,
    },
    /// A command could not be encoded, or a reply did not decode (a wrong length or value breaks the
    /// step).
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    /// The rig file's calibration refused a conversion (a length outside the stroke, a speed the card
    /// cannot express, ...).
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
}

impl MaestroError {
    /// Whether the link failed (silent, gone, garbled, out of step), as opposed to a bad value or card errors.
    pub fn is_link_failure(&self) -> bool {
        self.is_disconnection() || self.breaks_step() || matches!(self, MaestroError::OutOfStep { .. })
    }

    /// Whether the port itself is gone (closed, or failing with errors a serial port only gives when the
    /// device is gone): nothing can be sent or heard again on it.
    pub fn is_disconnection(&self) -> bool {
        matches!(self, MaestroError::Disconnected { .. } | MaestroError::Io { .. })
    }

    /// Whether the error means the replies can no longer be trusted to answer the queries they follow.
    pub fn breaks_step(&self) -> bool {
        use ProtocolError as P;
        matches!(
            self,
            MaestroError::Timeout { .. }
                | MaestroError::Implausible { .. }
                | MaestroError::Unsolicited { .. }
                | MaestroError::Protocol(
                    P::ReplyLength { .. } | P::BadPosition { .. } | P::BadMovingState { .. }
                )
        )
    }
}

/// A question to the card.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Query {
    /// Get Position of a servo or output channel: the pulse it sends.
    Position(u8),
    /// Get Position of an analog input channel: 0–1023.
    Input(u8),
    /// Get Errors: the error register (the read clears it on the card).
    Errors,
    /// Get Moving State: whether a speed- or acceleration-limited ramp still runs (Mini Maestro only).
    MovingState,
}

/// The card's answer to a [`Query`], checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    /// To [`Query::Position`]: the pulse the channel is sending (within its role's range and ramp).
    Pulse(Pulse),
    /// To [`Query::Input`]: the input's reading, 0–1023.
    Input(u16),
    /// To [`Query::Errors`]: the error register, documented bits only.
    Errors(MaestroErrors),
    /// To [`Query::MovingState`]: whether a ramp still runs.
    Moving(bool),
}

impl Query {
    fn command(self) -> Command {
        match self {
            Query::Position(channel) | Query::Input(channel) => Command::GetPosition { channel },
            Query::Errors => Command::GetErrors,
            Query::MovingState => Command::GetMovingState,
        }
    }
}

#[derive(Debug)]
enum Link {
    InStep,
    /// The port went away (why): nothing can be sent or heard on it again.
    Gone {
        message: String,
    },
    Draining {
        last_byte: Instant,
    },
    Probing {
        sent: Instant,
        reply: Vec<u8>,
        writes_before: u64,
    },
}

/// The query whose reply is awaited.
#[derive(Debug)]
struct Pending {
    query: Query,
    sent: Instant,
    reply: [u8; 2],
    got: usize,
    expected: usize,
    /// Writes before it: the card has applied them all once it answers.
    writes_before: u64,
}

/// A Maestro on a byte port.
pub struct Maestro<P: Port> {
    port: P,
    protocol: Protocol,
    /// The reply time-out: the longest wait for a whole reply, and the quiet interval of a drain.
    timeout: Duration,
    link: Link,
    /// Why the link is unverified, for messages.
    cause: String,
    watch: Watch,
    /// Each brake channel and its low level (from the rig file): what the probe reads back.
    brakes: Vec<(u8, Pulse)>,
    /// Whether target 0 on an actuator channel is safe whatever the card's state (the rig file says so).
    pulses_off_stops: bool,
    pending: Option<Pending>,
    writes: u64,
    confirmed: u64,
}

impl Maestro<Box<dyn serialport::SerialPort>> {
    /// Opens the card's command port (`/dev/ttyACM0` on Linux) with the compact protocol; `timeout` bounds
    /// every reply.
    pub fn open(path: &str, baud: u32, timeout: Duration) -> Result<Self, MaestroError> {
        let port = serialport::new(path, baud).timeout(timeout).open().map_err(|e| open_error(path, e))?;
        // Bytes left in the driver's buffers by an earlier session would be taken for the first reply.
        port.clear(serialport::ClearBuffer::All).map_err(|e| open_error(path, e))?;
        Ok(Maestro::new(port, Protocol::Compact, timeout))
    }

    /// Opens the port and protocol named in the rig file.
    pub fn open_rig(path: &str, rig: &RigFile) -> Result<Self, MaestroError> {
        let maestro = Self::open(path, rig.serial.baud, rig.serial.reply_timeout)?;
        Ok(maestro.with_protocol(rig.serial.protocol))
    }
}

fn open_error(path: &str, e: serialport::Error) -> MaestroError {
    let (path, message) = (path.to_string(), e.description.clone());
    match e.kind {
        serialport::ErrorKind::Io(io::ErrorKind::NotFound) => MaestroError::NoSuchDevice { path, message },
        serialport::ErrorKind::Io(io::ErrorKind::PermissionDenied) => {
            MaestroError::PermissionDenied { path, message }
        }
        // serialport reports both TIOCEXCL's EBUSY and a held flock as NoDevice.
        serialport::ErrorKind::NoDevice => MaestroError::Busy { path, message },
        _ => MaestroError::Open { path, message },
    }
}

/// Sorts an I/O error into the driver's three link failures.
fn link_error(command: &'static str, timeout: Duration, e: io::Error) -> MaestroError {
    use io::ErrorKind as K;
    let message = e.to_string();
    // EIO (5), ENXIO (6) and ENODEV (19) are what a vanished tty or USB device gives.
    let gone_errno = matches!(e.raw_os_error(), Some(5 | 6 | 19));
    match e.kind() {
        K::TimedOut | K::WouldBlock => MaestroError::Timeout { command, timeout, received: 0, expected: 0 },
        K::BrokenPipe | K::UnexpectedEof | K::ConnectionReset | K::ConnectionAborted | K::NotConnected => {
            MaestroError::Disconnected { command, message }
        }
        _ if gone_errno => MaestroError::Disconnected { command, message },
        _ => MaestroError::Io { command, message },
    }
}

/// Channels as one contiguous ascending block: its first channel.
fn contiguous(channels: &[u8]) -> Option<u8> {
    let first = *channels.first()?;
    let ok = channels.iter().enumerate().all(|(i, &c)| usize::from(c) == usize::from(first) + i);
    ok.then_some(first)
}

/// The (channel, target) pairs a command sets.
fn targets_of(command: &Command) -> Vec<(u8, Pulse)> {
    match command {
        Command::SetTarget { channel, target } => vec![(*channel, *target)],
        Command::SetMultipleTargets { first_channel, targets } => {
            targets.iter().enumerate().map(|(i, t)| (first_channel + i as u8, *t)).collect()
        }
        _ => Vec::new(),
    }
}

impl<P: Port> Maestro<P> {
    /// A card on an already open port whose replies time out after `timeout`. The link starts in step (the
    /// caller opened the port and cleared its buffers); [`Maestro::startup`] verifies it anyway.
    pub fn new(port: P, protocol: Protocol, timeout: Duration) -> Self {
        Maestro {
            port,
            protocol,
            timeout,
            link: Link::InStep,
            cause: String::new(),
            watch: Watch::default(),
            brakes: Vec::new(),
            pulses_off_stops: false,
            pending: None,
            writes: 0,
            confirmed: 0,
        }
    }

    /// The same card, framing commands in `protocol` from now on.
    pub fn with_protocol(mut self, protocol: Protocol) -> Self {
        self.protocol = protocol;
        self
    }

    /// The protocol commands are framed in.
    pub fn protocol(&self) -> Protocol {
        self.protocol
    }

    /// The port, giving up the driver.
    pub fn into_inner(self) -> P {
        self.port
    }

    /// Learns the rig file's channels: their ranges and levels (for the plausibility checks), the brakes
    /// (for the probe) and whether pulses off stop the actuators. [`Maestro::startup`] calls it.
    pub fn configure(&mut self, rig: &RigFile) {
        for cal in &rig.legs {
            let servo = Role::Servo { min: cal.pulse_min, max: cal.pulse_max };
            self.watch.channel_mut(cal.actuator_channel).role = servo;
            let (low, high) = (rig.brakes.lock_target, rig.brakes.release_target);
            self.watch.channel_mut(cal.brake_channel).role = Role::Output { low, high };
            if let Some(f) = &cal.feedback {
                self.watch.channel_mut(f.channel).role = Role::Input;
            }
        }
        self.brakes = rig.legs.iter().map(|c| (c.brake_channel, rig.brakes.lock_target)).collect();
        self.pulses_off_stops = rig.motion.pulses_off_stops_actuator;
    }

    /// Whether the replies can be trusted (see the module doc).
    pub fn in_step(&self) -> bool {
        matches!(self.link, Link::InStep)
    }

    /// Why the link is out of step (empty when in step).
    pub fn cause(&self) -> &str {
        &self.cause
    }

    /// Writes sent so far.
    pub fn writes(&self) -> u64 {
        self.writes
    }

    /// Writes the card has certainly applied: those before a query it has answered (it works in order).
    pub fn confirmed_writes(&self) -> u64 {
        self.confirmed
    }

    /// The last target this host sent to `channel`.
    pub fn last_target(&self, channel: u8) -> Option<Pulse> {
        self.watch.channel(channel).target().and_then(|t| Pulse::from_quarter_micros(t).ok())
    }

    /// Whether a query waits for its reply.
    pub fn is_pending(&self) -> bool {
        self.pending.is_some()
    }

    /// Trusts nothing more until a resynchronisation: drops the awaited query and starts draining.
    pub fn mark_out_of_step(&mut self, cause: &str) {
        if matches!(self.link, Link::Gone { .. }) {
            return;
        }
        if self.in_step() {
            self.cause = cause.to_string();
        }
        self.pending = None;
        self.link = Link::Draining { last_byte: Instant::now() };
    }

    /// Passes `result` on; an error that breaks the step first makes the link unverified, a disconnection
    /// makes it gone for good.
    fn guard<T>(&mut self, result: Result<T, MaestroError>) -> Result<T, MaestroError> {
        match &result {
            Err(MaestroError::Disconnected { message, .. } | MaestroError::Io { message, .. }) => {
                self.pending = None;
                self.cause = message.clone();
                self.link = Link::Gone { message: message.clone() };
            }
            Err(e) if e.breaks_step() => self.mark_out_of_step(&e.to_string()),
            _ => {}
        }
        result
    }

    /// The error for `command` on a port that went away, if it did.
    fn gone(&self, command: &'static str) -> Result<(), MaestroError> {
        match &self.link {
            Link::Gone { message } => Err(MaestroError::Disconnected { command, message: message.clone() }),
            _ => Ok(()),
        }
    }

    /// Whether a command is safe whatever the card's state: brake outputs low; pulses off on an actuator
    /// where the rig file says that stops it.
    fn safe_whatever(&self, command: &Command) -> bool {
        let targets = targets_of(command);
        !targets.is_empty()
            && targets.iter().all(|&(channel, target)| match self.watch.channel(channel).role {
                Role::Output { .. } => !target.is_output_high(),
                Role::Servo { .. } => target == Pulse::OFF && self.pulses_off_stops,
                Role::Unknown | Role::Input => false,
            })
    }

    /// Puts bytes on the wire without waiting for the card to take them. While the link is unverified a
    /// full output buffer fails at once: waiting cannot make a card that takes no bytes take a brake command,
    /// and the next resynchronisation step sends it again.
    fn write_raw(&mut self, name: &'static str, bytes: &[u8]) -> Result<(), MaestroError> {
        let timeout = if self.in_step() { self.timeout } else { Duration::from_millis(1) };
        self.port.set_timeout(timeout).map_err(|e| link_error(name, timeout, e))?;
        self.port.write_all(bytes).map_err(|e| link_error(name, timeout, e))?;
        self.writes += 1;
        Ok(())
    }

    fn send(&mut self, command: &Command) -> Result<(), MaestroError> {
        let bytes = command.encode(self.protocol)?;
        self.gone(command.name())?;
        if !self.in_step() && !self.safe_whatever(command) {
            return Err(MaestroError::OutOfStep { command: command.name(), cause: self.cause.clone() });
        }
        let written = self.write_raw(command.name(), &bytes);
        self.guard(written)?;
        match command {
            Command::SetSpeed { channel, speed } => self.watch.channel_mut(*channel).on_speed(*speed),
            _ => targets_of(command).into_iter().for_each(|(c, t)| self.watch.channel_mut(c).on_target(t)),
        }
        Ok(())
    }

    /// Sends a query without waiting for its reply ([`Maestro::poll`] collects it). Refused while the link
    /// is unverified, while another query waits, and when bytes nobody asked for are waiting (which makes
    /// the link unverified).
    pub fn begin(&mut self, query: Query) -> Result<(), MaestroError> {
        let command = query.command();
        let name = command.name();
        self.gone(name)?;
        if !self.in_step() {
            return Err(MaestroError::OutOfStep { command: name, cause: self.cause.clone() });
        }
        if self.pending.is_some() {
            return Err(MaestroError::QueryPending { command: name });
        }
        let bytes = command.encode(self.protocol)?;
        let waiting = self.port.bytes_waiting().map_err(|e| link_error(name, self.timeout, e));
        let stray = match self.guard(waiting)? {
            0 => Ok(()),
            bytes => Err(MaestroError::Unsolicited { bytes, when: "before a query" }),
        };
        self.guard(stray)?;
        let written = self.write_raw(name, &bytes);
        self.guard(written)?;
        self.watch.on_query_sent();
        let expected = command.reply_len();
        let writes_before = self.writes - 1;
        self.pending =
            Some(Pending { query, sent: Instant::now(), reply: [0; 2], got: 0, expected, writes_before });
        Ok(())
    }

    /// The awaited reply if it is complete (checked), `None` if it is still on its way; never blocks. An
    /// incomplete reply past the time-out is [`MaestroError::Timeout`].
    pub fn poll(&mut self) -> Result<Option<Answer>, MaestroError> {
        let step = self.step_reply(None);
        self.guard(step)
    }

    /// Sends a query and waits for its reply, at most one reply time-out in all.
    pub fn query(&mut self, query: Query) -> Result<Answer, MaestroError> {
        self.begin(query)?;
        self.wait()
    }

    /// Waits for the awaited reply, until one reply time-out after its query was sent.
    pub fn wait(&mut self) -> Result<Answer, MaestroError> {
        let Some(p) = &self.pending else {
            return Err(MaestroError::OutOfStep { command: "a reply", cause: "no query awaits one".into() });
        };
        let deadline = p.sent + self.timeout;
        loop {
            let wait = deadline.saturating_duration_since(Instant::now()).max(Duration::from_micros(100));
            let step = self.step_reply(Some(wait));
            if let Some(answer) = self.guard(step)? {
                return Ok(answer);
            }
        }
    }

    /// Reads what has arrived of the awaited reply (waiting up to `block` for the first byte, if given).
    fn step_reply(&mut self, block: Option<Duration>) -> Result<Option<Answer>, MaestroError> {
        let timeout = self.timeout;
        let Some(p) = self.pending.as_mut() else { return Ok(None) };
        let name = p.query.command().name();
        let err = |e| link_error(name, timeout, e);
        let need = p.expected - p.got;
        let ask = match block {
            Some(d) => {
                self.port.set_timeout(d).map_err(err)?;
                need
            }
            None => need.min(self.port.bytes_waiting().map_err(err)?),
        };
        if ask > 0 {
            match self.port.read(&mut p.reply[p.got..p.got + ask]) {
                Ok(0) => {
                    return Err(MaestroError::Disconnected { command: name, message: "end of file".into() });
                }
                Ok(n) => p.got += n,
                Err(e) if matches!(e.kind(), io::ErrorKind::Interrupted | io::ErrorKind::TimedOut) => {}
                Err(e) => return Err(err(e)),
            }
        }
        if p.got == p.expected {
            return self.finish().map(Some);
        }
        if p.sent.elapsed() >= timeout {
            let (received, expected) = (p.got, p.expected);
            return Err(MaestroError::Timeout { command: name, timeout, received, expected });
        }
        Ok(None)
    }

    /// The complete reply, decoded and checked; nothing may follow it.
    fn finish(&mut self) -> Result<Answer, MaestroError> {
        let p = self.pending.take().expect("a complete reply");
        let name = p.query.command().name();
        let observed = Instant::now();
        let raw = u16::from_le_bytes(p.reply);
        let implausible = |channel, reason| MaestroError::Implausible { command: name, channel, reason };
        let answer = match p.query {
            Query::Position(channel) => {
                if raw > MAX_U14 {
                    return Err(ProtocolError::BadPosition { value: raw }.into());
                }
                let watch = self.watch.channel_mut(channel);
                watch.check(raw, observed).map_err(|r| implausible(Some(channel), r))?;
                watch.accept(raw, p.sent);
                Answer::Pulse(Pulse::from_quarter_micros(raw)?)
            }
            Query::Input(channel) if raw > MAX_INPUT => {
                return Err(implausible(Some(channel), Implausible::NotAnInput { value: raw }));
            }
            Query::Input(_) => Answer::Input(raw),
            Query::Errors => Answer::Errors(check_errors(&p.reply).map_err(|r| implausible(None, r))?),
            Query::MovingState => Answer::Moving(decode_moving_state(&p.reply[..1])?),
        };
        let after = self.port.bytes_waiting().map_err(|e| link_error(name, self.timeout, e))?;
        if after > 0 {
            return Err(MaestroError::Unsolicited { bytes: after, when: "after a reply" });
        }
        self.confirmed = p.writes_before;
        Ok(answer)
    }
}

/// A Get Errors reply with only documented bits.
fn check_errors(reply: &[u8]) -> Result<MaestroErrors, Implausible> {
    let errors = decode_errors(reply).expect("two bytes");
    if errors.0 & !DOCUMENTED_ERRORS != 0 {
        return Err(Implausible::ErrorBits { value: errors.0 });
    }
    Ok(errors)
}

impl<P: Port> std::fmt::Debug for Maestro<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Maestro")
            .field("protocol", &self.protocol)
            .field("timeout", &self.timeout)
            .field("link", &self.link)
            .finish()
    }
}

mod commands;
mod resync;
#[cfg(test)]
mod tests;

pub use commands::{ActuatorHold, ShutdownReport, StartupReport};
pub use resync::Resync;
