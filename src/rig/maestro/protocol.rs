//! The Maestro serial protocol: pure encoding of commands and decoding of replies, no I/O.
//!
//! Commands are a command byte with its most significant bit set followed by data bytes that never have it set;
//! 14-bit values travel as two 7-bit data bytes, low bits first. The Pololu protocol variant prefixes
//! `0xAA, device number` and sends the command byte with its MSB cleared, so several Pololu devices can share
//! one line. Replies are plain bytes (8 bits each).
//!
//! Units are fixed here, once: targets and positions of servo channels are [`Pulse`]s in quarter-microseconds
//! (the card's own unit); speed is in (0.25 µs)/(10 ms) and acceleration in (0.25 µs)/(10 ms)/(80 ms), both
//! raw `u16` as the card takes them. What a pulse means for a leg is [`super::rigfile`]'s business.

use std::fmt;
use thiserror::Error;

/// Command bytes (compact protocol; [`Protocol::Pololu`] sends them with the MSB cleared).
pub mod cmd {
    /// Set Target: channel, target (two data bytes).
    pub const SET_TARGET: u8 = 0x84;
    /// Set Multiple Targets: count, first channel, then two data bytes per target.
    pub const SET_MULTIPLE_TARGETS: u8 = 0x9F;
    /// Set Speed: channel, speed (two data bytes).
    pub const SET_SPEED: u8 = 0x87;
    /// Set Acceleration: channel, acceleration (two data bytes).
    pub const SET_ACCELERATION: u8 = 0x89;
    /// Get Position: channel; the card answers two bytes.
    pub const GET_POSITION: u8 = 0x90;
    /// Get Moving State: no data; the card answers one byte.
    pub const GET_MOVING_STATE: u8 = 0x93;
    /// Get Errors: no data; the card answers two bytes.
    pub const GET_ERRORS: u8 = 0xA1;
    /// Go Home: no data, no answer.
    pub const GO_HOME: u8 = 0xA2;
    /// Start of a Pololu-protocol packet (also the baud-rate indication byte on the TTL port).
    pub const POLOLU_START: u8 = 0xAA;
}

/// Largest value two 7-bit data bytes carry.
pub const MAX_U14: u16 = 0x3FFF;
/// Channels of the largest Maestro (Mini Maestro 24).
pub const MAX_CHANNELS: u8 = 24;
/// Largest Pololu-protocol device number (it travels as a data byte).
pub const MAX_DEVICE_NUMBER: u8 = 0x7F;
/// Default Pololu-protocol device number of a Maestro.
pub const DEFAULT_DEVICE_NUMBER: u8 = 12;
/// Targets at or above this drive a channel configured as a digital output high.
pub const OUTPUT_HIGH_THRESHOLD: u16 = 6000;

/// A value that cannot be put on the wire, or a reply that makes no sense.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProtocolError {
    /// A pulse, target, speed or acceleration above [`MAX_U14`], which two data bytes cannot carry.
    #[error("{what} = {value} does not fit the 14 bits of two data bytes (at most {MAX_U14})")]
    TooLarge {
        /// Which value (`target`, `speed`, `acceleration`, `pulse (quarter-µs)`).
        what: &'static str,
        /// The value, in its wire unit.
        value: u32,
    },
    /// A pulse in microseconds is NaN, negative or longer than [`MAX_U14`] quarter-microseconds.
    #[error("pulse of {micros} µs is not a number the card can take (0 to {} µs)", MAX_U14 as f64 / 4.0)]
    BadMicros {
        /// The pulse asked for, µs.
        micros: f64,
    },
    /// A command names a channel at or above [`MAX_CHANNELS`] (for Set Multiple Targets: the block's last
    /// channel).
    #[error("channel {channel} does not exist (a Maestro has at most {MAX_CHANNELS} channels)")]
    BadChannel {
        /// The channel, 0-based.
        channel: u32,
    },
    /// A Set Multiple Targets with an empty list of targets.
    #[error("Set Multiple Targets needs at least one target")]
    NoTargets,
    /// A Pololu-protocol device number above [`MAX_DEVICE_NUMBER`].
    #[error("device number {device} does not fit a data byte (at most {MAX_DEVICE_NUMBER})")]
    BadDevice {
        /// The device number.
        device: u8,
    },
    /// A reply of another length than the command's.
    #[error("reply of {found} bytes to {command}, expected {expected}")]
    ReplyLength {
        /// The command's name ([`Command::name`]).
        command: &'static str,
        /// Bytes its reply has ([`Command::reply_len`]).
        expected: usize,
        /// Bytes the reply had.
        found: usize,
    },
    /// A Get Moving State reply other than 0 or 1.
    #[error("moving-state reply byte {byte:#04x}, expected 0x00 or 0x01")]
    BadMovingState {
        /// The byte received.
        byte: u8,
    },
    /// A Get Position reply of a servo or output channel above [`MAX_U14`] quarter-microseconds.
    #[error("position reply {value} is beyond the 14-bit range of a pulse")]
    BadPosition {
        /// The 16-bit value received (low byte first).
        value: u16,
    },
}

/// A servo pulse width (or output level) in quarter-microseconds, the card's unit; 0 means "no pulses".
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Pulse(u16);

impl Pulse {
    /// Target 0: the card stops sending pulses (the servo goes limp; an output goes low).
    pub const OFF: Pulse = Pulse(0);

    /// A pulse in quarter-microseconds; values beyond 14 bits are refused.
    pub fn from_quarter_micros(quarter_us: u16) -> Result<Pulse, ProtocolError> {
        check_u14("pulse (quarter-µs)", quarter_us)?;
        Ok(Pulse(quarter_us))
    }

    /// A pulse in microseconds, rounded to the nearest quarter; NaN, negative or too long pulses are refused.
    pub fn from_micros(micros: f64) -> Result<Pulse, ProtocolError> {
        let quarters = (micros * 4.0).round();
        if !(0.0..=f64::from(MAX_U14)).contains(&quarters) {
            return Err(ProtocolError::BadMicros { micros });
        }
        Ok(Pulse(quarters as u16))
    }

    /// The pulse in quarter-microseconds, the unit on the wire.
    pub fn quarter_micros(self) -> u16 {
        self.0
    }

    /// The pulse in microseconds.
    pub fn micros(self) -> f64 {
        f64::from(self.0) / 4.0
    }

    /// Whether a channel configured as a digital output is driven high by this target.
    pub fn is_output_high(self) -> bool {
        self.0 >= OUTPUT_HIGH_THRESHOLD
    }
}

impl fmt::Display for Pulse {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} µs", self.micros())
    }
}

fn check_u14(what: &'static str, value: u16) -> Result<(), ProtocolError> {
    if value > MAX_U14 {
        return Err(ProtocolError::TooLarge { what, value: u32::from(value) });
    }
    Ok(())
}

fn check_channel(channel: u8) -> Result<(), ProtocolError> {
    if channel >= MAX_CHANNELS {
        return Err(ProtocolError::BadChannel { channel: u32::from(channel) });
    }
    Ok(())
}

/// A 14-bit value as two data bytes `[low 7 bits, high 7 bits]`; larger values are refused.
pub fn encode_u14(what: &'static str, value: u16) -> Result<[u8; 2], ProtocolError> {
    check_u14(what, value)?;
    Ok([(value & 0x7F) as u8, ((value >> 7) & 0x7F) as u8])
}

/// The 14-bit value of two data bytes (their MSBs are ignored, as the card does).
pub fn decode_u14(lo: u8, hi: u8) -> u16 {
    u16::from(lo & 0x7F) | (u16::from(hi & 0x7F) << 7)
}

/// Which of the card's two binary protocols frames the commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Protocol {
    /// `command, data…`: the card is alone on its line (the USB command port).
    #[default]
    Compact,
    /// `0xAA, device, command & 0x7F, data…`: for a daisy chain of Pololu devices.
    Pololu {
        /// The card's device number, 0–[`MAX_DEVICE_NUMBER`] (a Maestro's default:
        /// [`DEFAULT_DEVICE_NUMBER`]).
        device: u8,
    },
}

/// One command to the card.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    /// The target of one channel: the pulse a servo channel ramps to, or an output channel's level.
    SetTarget {
        /// The channel, 0-based.
        channel: u8,
        /// The pulse; [`Pulse::OFF`] stops the pulses, an output is high at or above
        /// [`OUTPUT_HIGH_THRESHOLD`].
        target: Pulse,
    },
    /// Targets for the channels `first_channel, first_channel + 1, …` in one packet (Mini Maestro only).
    SetMultipleTargets {
        /// The block's first channel, 0-based.
        first_channel: u8,
        /// One target per channel of the block, in channel order.
        targets: Vec<Pulse>,
    },
    /// Speed limit in (0.25 µs)/(10 ms); 0 = unlimited.
    SetSpeed {
        /// The channel, 0-based.
        channel: u8,
        /// The limit, (0.25 µs)/(10 ms).
        speed: u16,
    },
    /// Acceleration limit in (0.25 µs)/(10 ms)/(80 ms); 0 = unlimited (the card uses 0–255).
    SetAcceleration {
        /// The channel, 0-based.
        channel: u8,
        /// The limit, (0.25 µs)/(10 ms)/(80 ms).
        acceleration: u16,
    },
    /// The channel's position: the pulse a servo or output channel is sending (quarter-µs), or an input
    /// channel's reading (0–1023).
    GetPosition {
        /// The channel, 0-based.
        channel: u8,
    },
    /// Whether any speed- or acceleration-limited channel is still ramping (Mini Maestro only).
    GetMovingState,
    /// The error register ([`MaestroErrors`]); the card clears it on this read.
    GetErrors,
    /// Every channel to its home setting (as configured in the Control Center), as after an error.
    GoHome,
}

impl Command {
    /// The command byte (compact form, MSB set).
    pub fn code(&self) -> u8 {
        match self {
            Command::SetTarget { .. } => cmd::SET_TARGET,
            Command::SetMultipleTargets { .. } => cmd::SET_MULTIPLE_TARGETS,
            Command::SetSpeed { .. } => cmd::SET_SPEED,
            Command::SetAcceleration { .. } => cmd::SET_ACCELERATION,
            Command::GetPosition { .. } => cmd::GET_POSITION,
            Command::GetMovingState => cmd::GET_MOVING_STATE,
            Command::GetErrors => cmd::GET_ERRORS,
            Command::GoHome => cmd::GO_HOME,
        }
    }

    /// The command's name as Pololu's documentation spells it.
    pub fn name(&self) -> &'static str {
        match self {
            Command::SetTarget { .. } => "Set Target",
            Command::SetMultipleTargets { .. } => "Set Multiple Targets",
            Command::SetSpeed { .. } => "Set Speed",
            Command::SetAcceleration { .. } => "Set Acceleration",
            Command::GetPosition { .. } => "Get Position",
            Command::GetMovingState => "Get Moving State",
            Command::GetErrors => "Get Errors",
            Command::GoHome => "Go Home",
        }
    }

    /// How many bytes the card answers with (0 for the commands it does not answer).
    pub fn reply_len(&self) -> usize {
        match self {
            Command::GetPosition { .. } | Command::GetErrors => 2,
            Command::GetMovingState => 1,
            _ => 0,
        }
    }

    /// The data bytes that follow the command byte.
    fn data(&self) -> Result<Vec<u8>, ProtocolError> {
        let channel_and = |channel: u8, what: &'static str, value: u16| -> Result<Vec<u8>, ProtocolError> {
            check_channel(channel)?;
            let [lo, hi] = encode_u14(what, value)?;
            Ok(vec![channel, lo, hi])
        };
        match self {
            Command::SetTarget { channel, target } => channel_and(*channel, "target", target.0),
            Command::SetMultipleTargets { first_channel, targets } => {
                multiple_targets_data(*first_channel, targets)
            }
            Command::SetSpeed { channel, speed } => channel_and(*channel, "speed", *speed),
            Command::SetAcceleration { channel, acceleration } => {
                channel_and(*channel, "acceleration", *acceleration)
            }
            Command::GetPosition { channel } => {
                check_channel(*channel)?;
                Ok(vec![*channel])
            }
            Command::GetMovingState | Command::GetErrors | Command::GoHome => Ok(Vec::new()),
        }
    }

    /// The bytes of the command in `protocol`.
    pub fn encode(&self, protocol: Protocol) -> Result<Vec<u8>, ProtocolError> {
        let data = self.data()?;
        let mut bytes = match protocol {
            Protocol::Compact => vec![self.code()],
            Protocol::Pololu { device } => {
                if device > MAX_DEVICE_NUMBER {
                    return Err(ProtocolError::BadDevice { device });
                }
                vec![cmd::POLOLU_START, device, self.code() & 0x7F]
            }
        };
        bytes.extend(data);
        Ok(bytes)
    }
}

fn multiple_targets_data(first_channel: u8, targets: &[Pulse]) -> Result<Vec<u8>, ProtocolError> {
    if targets.is_empty() {
        return Err(ProtocolError::NoTargets);
    }
    check_channel(first_channel)?;
    // The whole block must exist: the last channel is first + count - 1.
    let last = u32::from(first_channel) + targets.len() as u32 - 1;
    if last >= u32::from(MAX_CHANNELS) {
        return Err(ProtocolError::BadChannel { channel: last });
    }
    let mut data = vec![targets.len() as u8, first_channel];
    for target in targets {
        data.extend(encode_u14("target", target.0)?);
    }
    Ok(data)
}

fn check_reply_len(command: &'static str, reply: &[u8], expected: usize) -> Result<(), ProtocolError> {
    if reply.len() != expected {
        return Err(ProtocolError::ReplyLength { command, expected, found: reply.len() });
    }
    Ok(())
}

/// The raw 16-bit value of a Get Position reply (low byte first): a pulse for a servo channel, 0–1023 for an
/// analog input.
pub fn decode_position_raw(reply: &[u8]) -> Result<u16, ProtocolError> {
    check_reply_len("Get Position", reply, 2)?;
    Ok(u16::from_le_bytes([reply[0], reply[1]]))
}

/// A Get Position reply for a servo or output channel: the pulse the card is sending.
pub fn decode_position(reply: &[u8]) -> Result<Pulse, ProtocolError> {
    let value = decode_position_raw(reply)?;
    Pulse::from_quarter_micros(value).map_err(|_| ProtocolError::BadPosition { value })
}

/// A Get Errors reply (error bits 0–7, then 8–15).
pub fn decode_errors(reply: &[u8]) -> Result<MaestroErrors, ProtocolError> {
    check_reply_len("Get Errors", reply, 2)?;
    Ok(MaestroErrors(u16::from_le_bytes([reply[0], reply[1]])))
}

/// A Get Moving State reply: whether any speed- or acceleration-limited channel is still ramping.
pub fn decode_moving_state(reply: &[u8]) -> Result<bool, ProtocolError> {
    check_reply_len("Get Moving State", reply, 1)?;
    match reply[0] {
        0 => Ok(false),
        1 => Ok(true),
        byte => Err(ProtocolError::BadMovingState { byte }),
    }
}

/// The card's error register. Reading it (Get Errors) clears it on the card.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MaestroErrors(pub u16);

impl MaestroErrors {
    /// A byte's stop bit was not where expected (usually a baud rate other than the card's).
    pub const SERIAL_SIGNAL: u16 = 1 << 0;
    /// The UART's hardware buffer overflowed.
    pub const SERIAL_OVERRUN: u16 = 1 << 1;
    /// The firmware's receive buffer was full and a received byte was lost.
    pub const SERIAL_RX_BUFFER_FULL: u16 = 1 << 2;
    /// A packet's CRC byte did not match (CRC mode only); the packet was ignored.
    pub const SERIAL_CRC: u16 = 1 << 3;
    /// A malformed packet: an unknown command byte, or a packet cut short by another command.
    pub const SERIAL_PROTOCOL: u16 = 1 << 4;
    /// The card's serial timeout (when configured) passed without a valid command.
    pub const SERIAL_TIMEOUT: u16 = 1 << 5;
    /// The card's script overflowed or underflowed its data stack.
    pub const SCRIPT_STACK: u16 = 1 << 6;
    /// The card's script overflowed or underflowed its call stack.
    pub const SCRIPT_CALL_STACK: u16 = 1 << 7;
    /// The card's script's program counter went out of bounds.
    pub const SCRIPT_PROGRAM_COUNTER: u16 = 1 << 8;

    /// The documented bits and their names (Maestro user's guide, "Errors").
    pub const NAMED: [(u16, &'static str); 9] = [
        (Self::SERIAL_SIGNAL, "serial signal error"),
        (Self::SERIAL_OVERRUN, "serial overrun error"),
        (Self::SERIAL_RX_BUFFER_FULL, "serial RX buffer full"),
        (Self::SERIAL_CRC, "serial CRC error"),
        (Self::SERIAL_PROTOCOL, "serial protocol error"),
        (Self::SERIAL_TIMEOUT, "serial timeout error"),
        (Self::SCRIPT_STACK, "script stack error"),
        (Self::SCRIPT_CALL_STACK, "script call stack error"),
        (Self::SCRIPT_PROGRAM_COUNTER, "script program counter error"),
    ];

    /// Whether no bit is set.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Whether every bit set in `bit` is set in the register.
    pub fn contains(self, bit: u16) -> bool {
        self.0 & bit == bit
    }

    /// The names of the bits that are set; undocumented bits appear as `bit N`.
    pub fn names(self) -> Vec<String> {
        (0..16)
            .map(|n| 1u16 << n)
            .filter(|bit| self.0 & bit != 0)
            .map(|bit| match Self::NAMED.iter().find(|(b, _)| *b == bit) {
                Some((_, name)) => (*name).to_string(),
                None => format!("bit {}", bit.trailing_zeros()),
            })
            .collect()
    }
}

impl fmt::Display for MaestroErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return write!(f, "no errors");
        }
        write!(f, "{:#06x} ({})", self.0, self.names().join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn us(micros: f64) -> Pulse {
        Pulse::from_micros(micros).unwrap()
    }

    #[test]
    fn set_target_matches_pololus_example() {
        // User's guide, "Serial Servo Commands": 1500 µs on channel 2.
        let c = Command::SetTarget { channel: 2, target: us(1500.0) };
        assert_eq!(c.encode(Protocol::Compact).unwrap(), [0x84, 0x02, 0x70, 0x2E]);
        assert_eq!(c.encode(Protocol::Pololu { device: 12 }).unwrap(), [0xAA, 0x0C, 0x04, 0x02, 0x70, 0x2E]);
    }

    #[test]
    fn set_target_channel_0_matches_the_compact_protocol_example() {
        let c = Command::SetTarget { channel: 0, target: us(1500.0) };
        assert_eq!(c.encode(Protocol::Compact).unwrap(), [0x84, 0x00, 0x70, 0x2E]);
    }

    #[test]
    fn set_multiple_targets_matches_pololus_example() {
        // "to set channel 3 to 0 (off) and channel 4 to 6000 (neutral)".
        let c = Command::SetMultipleTargets { first_channel: 3, targets: vec![Pulse::OFF, us(1500.0)] };
        assert_eq!(c.encode(Protocol::Compact).unwrap(), [0x9F, 0x02, 0x03, 0x00, 0x00, 0x70, 0x2E]);
        assert_eq!(
            c.encode(Protocol::Pololu { device: 12 }).unwrap(),
            [0xAA, 0x0C, 0x1F, 0x02, 0x03, 0x00, 0x00, 0x70, 0x2E]
        );
    }

    #[test]
    fn set_speed_matches_pololus_example() {
        // "0x87, 0x05, 0x0C, 0x01 sets the speed of servo channel 5 to a value of 140".
        let c = Command::SetSpeed { channel: 5, speed: 140 };
        assert_eq!(c.encode(Protocol::Compact).unwrap(), [0x87, 0x05, 0x0C, 0x01]);
        assert_eq!(c.encode(Protocol::Pololu { device: 12 }).unwrap(), [0xAA, 0x0C, 0x07, 0x05, 0x0C, 0x01]);
    }

    #[test]
    fn set_acceleration_uses_the_same_layout() {
        // No byte example in the guide; the layout is "0x89, channel, acceleration low bits, high bits".
        let c = Command::SetAcceleration { channel: 1, acceleration: 255 };
        assert_eq!(c.encode(Protocol::Compact).unwrap(), [0x89, 0x01, 0x7F, 0x01]);
        assert_eq!(c.encode(Protocol::Pololu { device: 3 }).unwrap(), [0xAA, 0x03, 0x09, 0x01, 0x7F, 0x01]);
    }

    #[test]
    fn queries_and_go_home_encode_as_documented() {
        let p = Protocol::Pololu { device: 12 };
        assert_eq!(Command::GetPosition { channel: 7 }.encode(Protocol::Compact).unwrap(), [0x90, 0x07]);
        assert_eq!(Command::GetPosition { channel: 7 }.encode(p).unwrap(), [0xAA, 0x0C, 0x10, 0x07]);
        assert_eq!(Command::GetMovingState.encode(Protocol::Compact).unwrap(), [0x93]);
        assert_eq!(Command::GetMovingState.encode(p).unwrap(), [0xAA, 0x0C, 0x13]);
        assert_eq!(Command::GetErrors.encode(Protocol::Compact).unwrap(), [0xA1]);
        assert_eq!(Command::GetErrors.encode(p).unwrap(), [0xAA, 0x0C, 0x21]);
        assert_eq!(Command::GoHome.encode(Protocol::Compact).unwrap(), [0xA2]);
        assert_eq!(Command::GoHome.encode(p).unwrap(), [0xAA, 0x0C, 0x22]);
    }

    #[test]
    fn replies_decode() {
        // 6000 = 0x1770, low byte first.
        assert_eq!(decode_position(&[0x70, 0x17]).unwrap(), us(1500.0));
        assert_eq!(decode_position_raw(&[0xFF, 0x03]).unwrap(), 1023);
        assert_eq!(
            decode_position(&[0x00, 0x40]),
            Err(ProtocolError::BadPosition { value: 0x4000 }),
            "a pulse beyond 14 bits is a garbled reply"
        );
        assert!(matches!(decode_position(&[0x70]), Err(ProtocolError::ReplyLength { found: 1, .. })));
        let e = decode_errors(&[0x10, 0x01]).unwrap();
        assert!(
            e.contains(MaestroErrors::SERIAL_PROTOCOL) && e.contains(MaestroErrors::SCRIPT_PROGRAM_COUNTER)
        );
        assert_eq!(e.names(), ["serial protocol error", "script program counter error"]);
        assert_eq!(e.to_string(), "0x0110 (serial protocol error, script program counter error)");
        assert_eq!(MaestroErrors(1 << 12).names(), ["bit 12"]);
        assert_eq!(MaestroErrors(0).to_string(), "no errors");
        assert!(!decode_moving_state(&[0]).unwrap());
        assert!(decode_moving_state(&[1]).unwrap());
        assert_eq!(decode_moving_state(&[2]), Err(ProtocolError::BadMovingState { byte: 2 }));
    }

    #[test]
    fn out_of_range_values_are_refused() {
        assert!(matches!(encode_u14("speed", 0x4000), Err(ProtocolError::TooLarge { value: 0x4000, .. })));
        assert!(Pulse::from_quarter_micros(0x4000).is_err());
        assert!(Pulse::from_micros(-1.0).is_err());
        assert!(Pulse::from_micros(f64::NAN).is_err());
        assert!(Pulse::from_micros(4096.0).is_err());
        assert_eq!(Pulse::from_micros(4095.75).unwrap().quarter_micros(), MAX_U14);
        let c = Command::SetSpeed { channel: 0, speed: 0x4000 };
        assert!(c.encode(Protocol::Compact).is_err());
        assert!(Command::GetPosition { channel: 24 }.encode(Protocol::Compact).is_err());
        let block = Command::SetMultipleTargets { first_channel: 22, targets: vec![Pulse::OFF; 3] };
        assert_eq!(block.encode(Protocol::Compact), Err(ProtocolError::BadChannel { channel: 24 }));
        let empty = Command::SetMultipleTargets { first_channel: 0, targets: vec![] };
        assert_eq!(empty.encode(Protocol::Compact), Err(ProtocolError::NoTargets));
        assert_eq!(
            Command::GoHome.encode(Protocol::Pololu { device: 128 }),
            Err(ProtocolError::BadDevice { device: 128 })
        );
    }

    #[test]
    fn from_micros_rounds_to_the_nearest_quarter() {
        assert_eq!(Pulse::from_micros(1000.1).unwrap().quarter_micros(), 4000);
        assert_eq!(Pulse::from_micros(1000.2).unwrap().quarter_micros(), 4001);
        assert_eq!(us(1500.0).micros(), 1500.0);
        assert!(us(1500.0).is_output_high() && !us(1499.75).is_output_high());
    }

    proptest! {
        #[test]
        fn every_14_bit_value_round_trips(value in 0u16..=MAX_U14) {
            let [lo, hi] = encode_u14("value", value).unwrap();
            prop_assert_eq!(decode_u14(lo, hi), value);
        }

        #[test]
        fn no_data_byte_has_the_msb_set(
            channel in 0u8..MAX_CHANNELS,
            value in 0u16..=MAX_U14,
            device in 0u8..=MAX_DEVICE_NUMBER,
            count in 1usize..=6,
        ) {
            let target = Pulse::from_quarter_micros(value).unwrap();
            let first_channel = channel.min(MAX_CHANNELS - count as u8);
            let commands = [
                Command::SetTarget { channel, target },
                Command::SetMultipleTargets { first_channel, targets: vec![target; count] },
                Command::SetSpeed { channel, speed: value },
                Command::SetAcceleration { channel, acceleration: value },
                Command::GetPosition { channel },
            ];
            for c in &commands {
                for protocol in [Protocol::Compact, Protocol::Pololu { device }] {
                    let bytes = c.encode(protocol).unwrap();
                    prop_assert!(bytes[0] & 0x80 != 0, "the first byte is a command byte");
                    prop_assert!(bytes[1..].iter().all(|b| b & 0x80 == 0), "{:02x?}", bytes);
                }
            }
        }

        #[test]
        fn position_replies_round_trip(value in 0u16..=MAX_U14) {
            let pulse = Pulse::from_quarter_micros(value).unwrap();
            prop_assert_eq!(decode_position(&value.to_le_bytes()).unwrap(), pulse);
        }
    }
}
