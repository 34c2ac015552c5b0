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
use super::rigfile::{BrakeState, CalibrationError, RigFile};
use super::watch::{Implausible, MAX_INPUT, Role, Watch};
use crate::model::LEGS;
use std::cmp::Ordering;
use std::io::{self, Read, Write};
use std::time::{Duration, Instant};
use thiserror::Error;

/// The error bits the card documents; a register with others set is not a Get Errors reply.
const DOCUMENTED_ERRORS: u16 = 0x01FF;
/// The name of the resynchronisation probe, for messages.
const PROBE: &str = "the probe (Get Errors and the brake positions)";
/// Longest drain at start-up: a line that is never quiet for a reply time-out is not a Maestro's.
const STARTUP_DRAIN: Duration = Duration::from_secs(2);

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
    #[error("serial port {path} does not exist ({message}); is the Maestro plugged in?")]
    NoSuchDevice { path: String, message: String },
    #[error("serial port {path} is busy (another program has it open): {message}")]
    Busy { path: String, message: String },
    #[error("no permission to open serial port {path} ({message}); is the user in the dialout group?")]
    PermissionDenied { path: String, message: String },
    #[error("cannot open serial port {path}: {message}")]
    Open { path: String, message: String },
    #[error(
        "the Maestro did not take or answer {command} within {timeout:?} (reply: {received} of {expected} bytes)"
    )]
    Timeout { command: &'static str, timeout: Duration, received: usize, expected: usize },
    #[error("the serial port closed during {command} ({message}); was the Maestro unplugged?")]
    Disconnected { command: &'static str, message: String },
    #[error("serial I/O error during {command}: {message}")]
    Io { command: &'static str, message: String },
    #[error("the Maestro reported errors: {errors}")]
    CardErrors { errors: MaestroErrors },
    #[error("{command} not sent: the serial link is out of step ({cause}) until it is resynchronised")]
    OutOfStep { command: &'static str, cause: String },
    #[error("implausible reply to {command}{}: {reason}", channel.map_or(String::new(), |c| format!(" of channel {c}")))]
    Implausible { command: &'static str, channel: Option<u8>, reason: Implausible },
    #[error("{bytes} bytes arrived {when} that nobody asked for")]
    Unsolicited { bytes: usize, when: &'static str },
    #[error("{command} asked while another query waits for its reply")]
    QueryPending { command: &'static str },
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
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
    Errors,
    MovingState,
}

/// The card's answer to a [`Query`], checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    Pulse(Pulse),
    Input(u16),
    Errors(MaestroErrors),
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

/// Where a resynchronisation stands after one [`Maestro::resync`] step.
#[derive(Debug)]
pub enum Resync {
    /// Waiting for the line to be quiet.
    Draining,
    /// The probe is out; its reply is awaited.
    Probing,
    /// Back in step; the error register the probe read (reading cleared it on the card).
    InStep(MaestroErrors),
    /// The probe failed (why); the link drains again.
    ProbeFailed(MaestroError),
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

/// How an actuator was left by [`Maestro::startup`] or [`Maestro::hold_actuators`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActuatorHold {
    /// The card was sending this pulse; its target is now that pulse, so any ramp stops there.
    Held(Pulse),
    /// The card was sending no pulses (position 0): nothing was sent, the actuator stays where it was and
    /// nobody knows where that is (unless feedback says). Its first target makes it travel at full speed
    /// from an unknown place: wait [`RigFile::full_stroke_time`] before trusting it stands still.
    Off,
}

/// What start-up found.
#[derive(Debug, Clone, PartialEq)]
pub struct StartupReport {
    /// The card's error register as start-up read it (reading clears it on the card).
    pub errors: MaestroErrors,
    pub actuators: [ActuatorHold; LEGS],
    /// Measured lengths of the legs with declared feedback, metres.
    pub feedback: [Option<f64>; LEGS],
}

/// What shutdown did: every brake output low; the actuators keep the last target this host sent (`None`:
/// it sent none), which the card ramps to — nothing was read to decide it.
#[derive(Debug, Clone, PartialEq)]
pub struct ShutdownReport {
    pub targets: [Option<Pulse>; LEGS],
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

    pub fn with_protocol(mut self, protocol: Protocol) -> Self {
        self.protocol = protocol;
        self
    }

    pub fn protocol(&self) -> Protocol {
        self.protocol
    }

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

    /// One step of the resynchronisation (module doc); never blocks. In step already: `InStep` with no errors.
    pub fn resync(&mut self) -> Result<Resync, MaestroError> {
        let now = Instant::now();
        self.gone(PROBE)?;
        let last_byte = match self.link {
            Link::InStep => return Ok(Resync::InStep(MaestroErrors(0))),
            Link::Gone { .. } => unreachable!("refused above"),
            Link::Probing { .. } => {
                let collected = self.collect_probe(now);
                return self.guard(collected);
            }
            Link::Draining { last_byte } => last_byte,
        };
        let drained = self.drain();
        if self.guard(drained)? > 0 {
            self.link = Link::Draining { last_byte: now };
            return Ok(Resync::Draining);
        }
        if now.saturating_duration_since(last_byte) < self.timeout {
            return Ok(Resync::Draining);
        }
        let sent = self.send_probe();
        match self.guard(sent) {
            Ok(()) => Ok(Resync::Probing),
            Err(e) if e.is_disconnection() => Err(e),
            // Could not send it (a full buffer, a stalled card): drain on, try again.
            Err(e) => {
                self.link = Link::Draining { last_byte: now };
                Ok(Resync::ProbeFailed(e))
            }
        }
    }

    /// Reads and discards what is waiting (at most a few kilobytes a call); returns how many bytes.
    fn drain(&mut self) -> Result<usize, MaestroError> {
        let err = |e| link_error("a drain", self.timeout, e);
        let mut buf = [0u8; 256];
        let mut total = 0;
        while total < 4096 {
            let waiting = self.port.bytes_waiting().map_err(err)?;
            if waiting == 0 {
                break;
            }
            let n = waiting.min(buf.len());
            match self.port.read(&mut buf[..n]) {
                Ok(0) => {
                    return Err(MaestroError::Disconnected {
                        command: "a drain",
                        message: "end of file".into(),
                    });
                }
                Ok(n) => total += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(err(e)),
            }
        }
        Ok(total)
    }

    /// The line was quiet: clear the input, lock the brakes (again), ask what the probe asks.
    fn send_probe(&mut self) -> Result<(), MaestroError> {
        self.port.discard_input().map_err(|e| link_error(PROBE, self.timeout, e))?;
        let (channels, lows): (Vec<u8>, Vec<Pulse>) = self.brakes.iter().copied().unzip();
        if !channels.is_empty() {
            self.set_channel_targets(&channels, &lows)?;
        }
        let mut bytes = Command::GetErrors.encode(self.protocol)?;
        for &channel in &channels {
            bytes.extend(Command::GetPosition { channel }.encode(self.protocol)?);
        }
        self.write_raw(PROBE, &bytes)?;
        self.link = Link::Probing { sent: Instant::now(), reply: Vec::new(), writes_before: self.writes - 1 };
        Ok(())
    }

    fn collect_probe(&mut self, now: Instant) -> Result<Resync, MaestroError> {
        let expected = 2 + 2 * self.brakes.len();
        let err = |e| link_error(PROBE, self.timeout, e);
        let waiting = self.port.bytes_waiting().map_err(err)?;
        let Link::Probing { sent, reply, writes_before } = &mut self.link else {
            unreachable!("collecting a probe that is not out")
        };
        if waiting > 0 {
            // One byte more than expected is enough to know there is too much.
            let mut buf = vec![0u8; waiting.min(expected + 1 - reply.len())];
            match self.port.read(&mut buf) {
                Ok(0) => {
                    return Err(MaestroError::Disconnected { command: PROBE, message: "end of file".into() });
                }
                Ok(n) => reply.extend_from_slice(&buf[..n]),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(err(e)),
            }
        }
        let (sent, writes_before, reply) = (*sent, *writes_before, reply.clone());
        let done = now.saturating_duration_since(sent) >= self.timeout;
        if reply.len() <= expected && !done {
            return Ok(Resync::Probing);
        }
        let verdict = match reply.len().cmp(&expected) {
            Ordering::Greater => Err(MaestroError::Unsolicited { bytes: 1, when: "after the probe's reply" }),
            Ordering::Less => Err(MaestroError::Timeout {
                command: PROBE,
                timeout: self.timeout,
                received: reply.len(),
                expected,
            }),
            Ordering::Equal => self.check_probe(&reply, sent),
        };
        match verdict {
            Ok(errors) => {
                self.link = Link::InStep;
                self.cause.clear();
                self.confirmed = writes_before;
                Ok(Resync::InStep(errors))
            }
            Err(e) => {
                self.link = Link::Draining { last_byte: now };
                Ok(Resync::ProbeFailed(e))
            }
        }
    }

    /// The probe's reply, known to the byte: the error register (documented bits only), each brake low.
    fn check_probe(&mut self, reply: &[u8], sent: Instant) -> Result<MaestroErrors, MaestroError> {
        let implausible = |channel, reason| MaestroError::Implausible { command: PROBE, channel, reason };
        let errors = check_errors(&reply[..2]).map_err(|r| implausible(None, r))?;
        for (k, &(channel, low)) in self.brakes.iter().enumerate() {
            let value = u16::from_le_bytes([reply[2 + 2 * k], reply[3 + 2 * k]]);
            if value != low.quarter_micros() {
                let (lo, hi) = (low.quarter_micros(), low.quarter_micros());
                return Err(implausible(Some(channel), Implausible::OffTheRamp { value, lo, hi }));
            }
        }
        self.watch.on_query_sent();
        for &(channel, low) in &self.brakes {
            self.watch.channel_mut(channel).accept(low.quarter_micros(), sent);
        }
        Ok(errors)
    }

    /// Resynchronises, waiting: drains (giving up when the line is never quiet), then one probe.
    pub fn resync_blocking(&mut self) -> Result<MaestroErrors, MaestroError> {
        let give_up = Instant::now() + STARTUP_DRAIN;
        loop {
            match self.resync()? {
                Resync::InStep(errors) => return Ok(errors),
                Resync::ProbeFailed(e) => return Err(e),
                Resync::Draining if Instant::now() > give_up => {
                    return Err(MaestroError::Unsolicited { bytes: 0, when: "without a pause, unasked" });
                }
                Resync::Draining | Resync::Probing => std::thread::sleep(Duration::from_millis(1)),
            }
        }
    }

    pub fn set_target(&mut self, channel: u8, target: Pulse) -> Result<(), MaestroError> {
        self.send(&Command::SetTarget { channel, target })
    }

    /// Targets for the contiguous channels `first_channel, first_channel + 1, …` in one write.
    pub fn set_targets(&mut self, first_channel: u8, targets: &[Pulse]) -> Result<(), MaestroError> {
        self.send(&Command::SetMultipleTargets { first_channel, targets: targets.to_vec() })
    }

    /// Speed limit in (0.25 µs)/(10 ms); 0 = unlimited.
    pub fn set_speed(&mut self, channel: u8, speed: u16) -> Result<(), MaestroError> {
        self.send(&Command::SetSpeed { channel, speed })
    }

    /// Acceleration limit in (0.25 µs)/(10 ms)/(80 ms); 0 = unlimited.
    pub fn set_acceleration(&mut self, channel: u8, acceleration: u16) -> Result<(), MaestroError> {
        self.send(&Command::SetAcceleration { channel, acceleration })
    }

    /// The pulse the card is sending on a servo or output channel (not the actuator's physical position).
    pub fn get_position(&mut self, channel: u8) -> Result<Pulse, MaestroError> {
        match self.query(Query::Position(channel))? {
            Answer::Pulse(p) => Ok(p),
            other => unreachable!("Get Position answered {other:?}"),
        }
    }

    /// The reading of a channel configured as an input: 0–1023 for 0–5 V on an analog channel.
    pub fn read_input(&mut self, channel: u8) -> Result<u16, MaestroError> {
        match self.query(Query::Input(channel))? {
            Answer::Input(raw) => Ok(raw),
            other => unreachable!("Get Position answered {other:?}"),
        }
    }

    /// Whether a speed- or acceleration-limited ramp is still running (Mini Maestro only).
    pub fn get_moving_state(&mut self) -> Result<bool, MaestroError> {
        match self.query(Query::MovingState)? {
            Answer::Moving(m) => Ok(m),
            other => unreachable!("Get Moving State answered {other:?}"),
        }
    }

    /// The error register; the card clears it on this read.
    pub fn get_errors(&mut self) -> Result<MaestroErrors, MaestroError> {
        match self.query(Query::Errors)? {
            Answer::Errors(e) => Ok(e),
            other => unreachable!("Get Errors answered {other:?}"),
        }
    }

    /// Sends every channel to its home setting (as configured in the Control Center).
    pub fn go_home(&mut self) -> Result<(), MaestroError> {
        self.send(&Command::GoHome)
    }

    /// Targets for the given channels: one Set Multiple Targets when they are a contiguous block (the 4
    /// actuators, the 4 brakes by default), else one Set Target each.
    pub fn set_channel_targets(&mut self, channels: &[u8], targets: &[Pulse]) -> Result<(), MaestroError> {
        debug_assert_eq!(channels.len(), targets.len());
        match contiguous(channels) {
            Some(first) if channels.len() > 1 => self.set_targets(first, targets),
            _ => channels.iter().zip(targets).try_for_each(|(&c, &t)| self.set_target(c, t)),
        }
    }

    /// The four actuator targets (leg 1 first), in one write when the channels allow.
    pub fn set_actuator_pulses(&mut self, rig: &RigFile, pulses: [Pulse; LEGS]) -> Result<(), MaestroError> {
        self.set_channel_targets(&rig.actuator_channels(), &pulses)
    }

    /// The four actuator targets for leg lengths in metres; nothing is sent if any length is outside its
    /// calibrated stroke.
    pub fn set_lengths(&mut self, rig: &RigFile, lengths: [f64; LEGS]) -> Result<(), MaestroError> {
        let mut pulses = [Pulse::OFF; LEGS];
        for (leg, &length) in lengths.iter().enumerate() {
            pulses[leg] = rig.length_to_pulse(leg, length)?;
        }
        self.set_actuator_pulses(rig, pulses)
    }

    /// The four brake outputs (leg 1 first), in one write when the channels allow. No rule is checked here;
    /// while the link is unverified only locking goes out.
    pub fn set_brakes(&mut self, rig: &RigFile, states: [BrakeState; LEGS]) -> Result<(), MaestroError> {
        let targets = states.map(|s| rig.brake_target(s));
        self.set_channel_targets(&rig.brake_channels(), &targets)
    }

    /// Every brake output low: the safe state, sent whatever the link's state.
    pub fn lock_brakes(&mut self, rig: &RigFile) -> Result<(), MaestroError> {
        self.set_brakes(rig, [BrakeState::Locked; LEGS])
    }

    /// The pulses the card is sending to the four actuators (leg 1 first).
    pub fn actuator_pulses(&mut self, rig: &RigFile) -> Result<[Pulse; LEGS], MaestroError> {
        let mut pulses = [Pulse::OFF; LEGS];
        for (leg, channel) in rig.actuator_channels().into_iter().enumerate() {
            pulses[leg] = self.get_position(channel)?;
        }
        Ok(pulses)
    }

    /// The brake outputs as the card drives them (leg 1 first): an output channel's position at or above 6000
    /// is high (released). This is the card's output level, not a measurement of the brake itself.
    pub fn brake_states(&mut self, rig: &RigFile) -> Result<[BrakeState; LEGS], MaestroError> {
        let mut states = [BrakeState::Locked; LEGS];
        for (leg, channel) in rig.brake_channels().into_iter().enumerate() {
            if self.get_position(channel)?.is_output_high() {
                states[leg] = BrakeState::Released;
            }
        }
        Ok(states)
    }

    /// Measured leg lengths from the feedback inputs the rig file declares (`None` for legs without).
    pub fn read_feedback_lengths(&mut self, rig: &RigFile) -> Result<[Option<f64>; LEGS], MaestroError> {
        let mut lengths = [None; LEGS];
        for (leg, cal) in rig.legs.iter().enumerate() {
            if let Some(f) = &cal.feedback {
                let raw = self.read_input(f.channel)?;
                lengths[leg] = rig.feedback_to_length(leg, raw)?;
            }
        }
        Ok(lengths)
    }

    /// Stops every actuator where the card's ramp is now: each driven channel's target becomes its current
    /// pulse, read in step; channels the card is not driving are left alone. (Start-up only: a hold sent
    /// while a ramp runs lands a little behind it.)
    pub fn hold_actuators(&mut self, rig: &RigFile) -> Result<[ActuatorHold; LEGS], MaestroError> {
        let pulses = self.actuator_pulses(rig)?;
        let channels = rig.actuator_channels();
        let driven: Vec<usize> = (0..LEGS).filter(|&i| pulses[i] != Pulse::OFF).collect();
        let held_channels: Vec<u8> = driven.iter().map(|&i| channels[i]).collect();
        let held_pulses: Vec<Pulse> = driven.iter().map(|&i| pulses[i]).collect();
        self.set_channel_targets(&held_channels, &held_pulses)?;
        Ok(pulses.map(|p| if p == Pulse::OFF { ActuatorHold::Off } else { ActuatorHold::Held(p) }))
    }

    /// Start-up (SPEC §6): nothing from before is trusted, so it begins with a resynchronisation — every
    /// brake output low (first, because it is the safe state and needs no knowledge of the actuators), the
    /// line drained, then the probe, whose Get Errors is the card's answer (its bits are reported, not
    /// judged); then speed and acceleration per actuator channel; then every actuator held where the card has
    /// it (readings in step, checked against the calibrated range); then the feedback inputs, if any.
    pub fn startup(&mut self, rig: &RigFile) -> Result<StartupReport, MaestroError> {
        self.configure(rig);
        self.mark_out_of_step("start-up");
        let (channels, lows): (Vec<u8>, Vec<Pulse>) = self.brakes.iter().copied().unzip();
        self.set_channel_targets(&channels, &lows)?;
        let errors = self.resync_blocking()?;
        for (leg, cal) in rig.legs.iter().enumerate() {
            let speed = rig.speed_to_maestro(cal.speed, leg)?;
            self.set_speed(cal.actuator_channel, speed)?;
            self.set_acceleration(cal.actuator_channel, rig.motion.acceleration)?;
        }
        let actuators = self.hold_actuators(rig)?;
        let feedback = self.read_feedback_lengths(rig)?;
        Ok(StartupReport { errors, actuators, feedback })
    }

    /// Shutdown (SPEC §6): every brake output low, whatever the link's state. The actuators keep the last
    /// target this host sent (the card ramps there anyway): nothing is read to decide otherwise, so an
    /// out-of-step link cannot send them anywhere (docs/maestro.md, "Fault stop").
    pub fn shutdown(&mut self, rig: &RigFile) -> Result<ShutdownReport, MaestroError> {
        self.lock_brakes(rig)?;
        Ok(ShutdownReport { targets: rig.actuator_channels().map(|c| self.last_target(c)) })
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

#[cfg(test)]
mod tests;
