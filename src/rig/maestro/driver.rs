//! The Maestro driver: commands and queries over any byte port (a serial port, or a pseudo-terminal in the
//! tests), plus the start-up and shutdown sequences of SPEC §6.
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
//! The driver knows the wire and the rig file's channel map; it enforces no safety rule (how many brakes
//! may be released, when they may change): that is the controller's job.
//!
//! Failures are values, never panics: a silent card is [`MaestroError::Timeout`], a port that went away is
//! [`MaestroError::Disconnected`]. Each byte of a reply waits at most the port's timeout, so a reply waits
//! at most two timeouts. After a timeout the reply stream may be out of step (a late reply arrives when the
//! next one is expected): the connection should be dropped and reopened, which a faulting controller does.

use super::protocol::{
    Command, MaestroErrors, Protocol, ProtocolError, Pulse, decode_errors, decode_moving_state,
    decode_position, decode_position_raw,
};
use super::rigfile::{BrakeState, CalibrationError, RigFile};
use crate::model::LEGS;
use std::io::{self, Read, Write};
use std::time::Duration;
use thiserror::Error;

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
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
}

impl MaestroError {
    /// Whether the error means the card or the port is gone or silent (as opposed to a bad value).
    pub fn is_link_failure(&self) -> bool {
        matches!(
            self,
            MaestroError::Timeout { .. } | MaestroError::Disconnected { .. } | MaestroError::Io { .. }
        )
    }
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

/// What shutdown did.
#[derive(Debug, Clone, PartialEq)]
pub struct ShutdownReport {
    pub actuators: [ActuatorHold; LEGS],
}

/// A Maestro on a byte port.
pub struct Maestro<P: Read + Write> {
    port: P,
    protocol: Protocol,
    /// For messages only: the port enforces the timeout itself.
    timeout: Duration,
}

impl Maestro<Box<dyn serialport::SerialPort>> {
    /// Opens the card's command port (`/dev/ttyACM0` on Linux) with the compact protocol; `timeout` bounds
    /// every read and write.
    pub fn open(path: &str, baud: u32, timeout: Duration) -> Result<Self, MaestroError> {
        let port = serialport::new(path, baud).timeout(timeout).open().map_err(|e| open_error(path, e))?;
        // Bytes left in the driver's buffers by an earlier session would be taken for the first reply.
        port.clear(serialport::ClearBuffer::All).map_err(|e| open_error(path, e))?;
        Ok(Maestro { port, protocol: Protocol::Compact, timeout })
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

impl<P: Read + Write> Maestro<P> {
    /// A card on an already open port whose reads time out after `timeout` (for messages).
    pub fn new(port: P, protocol: Protocol, timeout: Duration) -> Self {
        Maestro { port, protocol, timeout }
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

    fn send(&mut self, command: &Command) -> Result<(), MaestroError> {
        let bytes = command.encode(self.protocol)?;
        let name = command.name();
        self.port.write_all(&bytes).map_err(|e| link_error(name, self.timeout, e))?;
        self.port.flush().map_err(|e| link_error(name, self.timeout, e))
    }

    /// Sends a query and reads its fixed-length reply.
    fn query(&mut self, command: &Command) -> Result<Vec<u8>, MaestroError> {
        self.send(command)?;
        let (name, expected) = (command.name(), command.reply_len());
        let mut reply = vec![0u8; expected];
        let mut received = 0;
        while received < expected {
            match self.port.read(&mut reply[received..]) {
                Ok(0) => {
                    let message = "end of file".to_string();
                    return Err(MaestroError::Disconnected { command: name, message });
                }
                Ok(n) => received += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    return Err(match link_error(name, self.timeout, e) {
                        MaestroError::Timeout { .. } => {
                            MaestroError::Timeout { command: name, timeout: self.timeout, received, expected }
                        }
                        other => other,
                    });
                }
            }
        }
        Ok(reply)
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
        let reply = self.query(&Command::GetPosition { channel })?;
        Ok(decode_position(&reply)?)
    }

    /// The reading of a channel configured as an input: 0–1023 for 0–5 V on an analog channel.
    pub fn read_input(&mut self, channel: u8) -> Result<u16, MaestroError> {
        let reply = self.query(&Command::GetPosition { channel })?;
        Ok(decode_position_raw(&reply)?)
    }

    /// Whether a speed- or acceleration-limited ramp is still running (Mini Maestro only).
    pub fn get_moving_state(&mut self) -> Result<bool, MaestroError> {
        let reply = self.query(&Command::GetMovingState)?;
        Ok(decode_moving_state(&reply)?)
    }

    /// The error register; the card clears it on this read.
    pub fn get_errors(&mut self) -> Result<MaestroErrors, MaestroError> {
        let reply = self.query(&Command::GetErrors)?;
        Ok(decode_errors(&reply)?)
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

    /// The four brake outputs (leg 1 first), in one write when the channels allow. No rule is checked here.
    pub fn set_brakes(&mut self, rig: &RigFile, states: [BrakeState; LEGS]) -> Result<(), MaestroError> {
        let targets = states.map(|s| rig.brake_target(s));
        self.set_channel_targets(&rig.brake_channels(), &targets)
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
    /// pulse; channels the card is not driving are left alone.
    pub fn hold_actuators(&mut self, rig: &RigFile) -> Result<[ActuatorHold; LEGS], MaestroError> {
        let pulses = self.actuator_pulses(rig)?;
        let channels = rig.actuator_channels();
        let driven: Vec<usize> = (0..LEGS).filter(|&i| pulses[i] != Pulse::OFF).collect();
        let held_channels: Vec<u8> = driven.iter().map(|&i| channels[i]).collect();
        let held_pulses: Vec<Pulse> = driven.iter().map(|&i| pulses[i]).collect();
        self.set_channel_targets(&held_channels, &held_pulses)?;
        Ok(pulses.map(|p| if p == Pulse::OFF { ActuatorHold::Off } else { ActuatorHold::Held(p) }))
    }

    /// Start-up (SPEC §6): the card must answer Get Errors (its bits are reported, not judged); then all
    /// brakes locked — first, because it is the safe state and needs no knowledge of the actuators —; then
    /// speed and acceleration per actuator channel; then every actuator held where the card has it; then
    /// the feedback inputs, if any, are read.
    pub fn startup(&mut self, rig: &RigFile) -> Result<StartupReport, MaestroError> {
        let errors = self.get_errors()?;
        self.set_brakes(rig, [BrakeState::Locked; LEGS])?;
        for (leg, cal) in rig.legs.iter().enumerate() {
            let speed = rig.speed_to_maestro(cal.speed, leg)?;
            self.set_speed(cal.actuator_channel, speed)?;
            self.set_acceleration(cal.actuator_channel, rig.motion.acceleration)?;
        }
        let actuators = self.hold_actuators(rig)?;
        let feedback = self.read_feedback_lengths(rig)?;
        Ok(StartupReport { errors, actuators, feedback })
    }

    /// Shutdown (SPEC §6): actuators held where the card has them, then all brakes locked. The brakes are
    /// commanded even when holding fails (a dead link fails both, and the card's own serial timeout then
    /// locks the brakes); the first error is returned.
    pub fn shutdown(&mut self, rig: &RigFile) -> Result<ShutdownReport, MaestroError> {
        let held = self.hold_actuators(rig);
        let locked = self.set_brakes(rig, [BrakeState::Locked; LEGS]);
        let actuators = held?;
        locked?;
        Ok(ShutdownReport { actuators })
    }
}

impl<P: Read + Write> std::fmt::Debug for Maestro<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Maestro").field("protocol", &self.protocol).field("timeout", &self.timeout).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::VecDeque;

    /// A scripted port for the pure parts (errors, framing); the real behaviour is tested on a pty.
    struct Script {
        written: Vec<u8>,
        replies: VecDeque<io::Result<Vec<u8>>>,
    }

    impl Read for Script {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            match self.replies.pop_front() {
                None => Err(io::Error::new(io::ErrorKind::TimedOut, "timed out")),
                Some(Err(e)) => Err(e),
                Some(Ok(bytes)) => {
                    buf[..bytes.len()].copy_from_slice(&bytes);
                    Ok(bytes.len())
                }
            }
        }
    }

    impl Write for Script {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            self.written.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    fn maestro(replies: Vec<io::Result<Vec<u8>>>) -> Maestro<Script> {
        let port = Script { written: Vec::new(), replies: replies.into() };
        Maestro::new(port, Protocol::Compact, Duration::from_millis(10))
    }

    #[test]
    fn a_reply_split_across_reads_is_assembled() {
        let mut m = maestro(vec![Ok(vec![0x70]), Ok(vec![0x17])]);
        assert_eq!(m.get_position(3).unwrap().micros(), 1500.0);
        assert_eq!(m.into_inner().written, [0x90, 0x03]);
    }

    #[test]
    fn a_half_reply_is_a_timeout_that_says_so() {
        let mut m = maestro(vec![Ok(vec![0x70])]);
        let e = m.get_errors().unwrap_err();
        assert!(matches!(e, MaestroError::Timeout { received: 1, expected: 2, .. }), "{e}");
        assert!(e.is_link_failure());
    }

    #[test]
    fn end_of_file_and_broken_pipes_are_disconnections() {
        let mut m = maestro(vec![Ok(vec![])]);
        assert!(matches!(m.get_moving_state(), Err(MaestroError::Disconnected { .. })));
        let mut m = maestro(vec![Err(io::Error::new(io::ErrorKind::BrokenPipe, "EPIPE"))]);
        assert!(matches!(m.get_moving_state(), Err(MaestroError::Disconnected { .. })));
        let mut m = maestro(vec![Err(io::Error::from_raw_os_error(5))]);
        assert!(matches!(m.get_moving_state(), Err(MaestroError::Disconnected { .. })));
    }

    #[test]
    fn non_contiguous_channels_fall_back_to_single_targets() {
        let mut m = maestro(vec![]);
        let p = Pulse::from_micros(1500.0).unwrap();
        m.set_channel_targets(&[0, 2], &[p, p]).unwrap();
        m.set_channel_targets(&[5, 6], &[p, p]).unwrap();
        let expected = [
            [0x84, 0x00, 0x70, 0x2E].as_slice(),
            &[0x84, 0x02, 0x70, 0x2E],
            &[0x9F, 0x02, 0x05, 0x70, 0x2E, 0x70, 0x2E],
        ]
        .concat();
        assert_eq!(m.into_inner().written, expected);
    }

    #[test]
    fn an_out_of_stroke_length_sends_nothing() {
        let rig = RigFile::default();
        let mut m = maestro(vec![]);
        let e = m.set_lengths(&rig, [0.30, 0.30, 0.50, 0.30]).unwrap_err();
        assert!(matches!(e, MaestroError::Calibration(CalibrationError::OutOfStroke { leg: 2, .. })), "{e}");
        assert!(m.into_inner().written.is_empty());
    }

    #[test]
    fn open_errors_name_the_path() {
        let e = Maestro::open("/dev/rbrps-no-such-port", 115_200, Duration::from_millis(50)).unwrap_err();
        assert!(matches!(e, MaestroError::NoSuchDevice { .. }), "{e:?}");
        assert!(e.to_string().contains("/dev/rbrps-no-such-port"), "{e}");
    }
}
