//! The rig file (TOML): how the robot hangs on the Maestro's channels, and the calibration between leg lengths
//! (metres) and pulses (quarter-µs) — the one place where the two units meet.
//!
//! It knows channels, levels, times and the linear length↔pulse map; it does not know the robot's kinematics
//! (the stroke here is the actuator's calibrated range, not the planner's limits) nor the safety policy. Every
//! key is optional: a missing key takes the SPEC §6 default ([`RigFile::default`]), and every value is checked
//! with an error that names the key. `rig.example.toml` at the repository root documents every key.
//!
//! Legs are indexed from 0 here (`legs[0]` is leg 1), as in the TOML array.

use super::protocol::{MAX_CHANNELS, MAX_DEVICE_NUMBER, MAX_U14, OUTPUT_HIGH_THRESHOLD, Protocol, Pulse};
use crate::model::LEGS;
use serde::Deserialize;
use std::time::Duration;
use thiserror::Error;

/// The stroke of the built-in robot's actuators (URDF `legN_slide` limits), metres.
pub const DEFAULT_STROKE: [f64; 2] = [0.2807, 0.3807];
/// The built-in robot's actuator speed (URDF `legN_slide` velocity), m/s.
pub const DEFAULT_ACTUATOR_SPEED: f64 = 0.020;
/// Analog inputs (channels 0–11 of a Mini Maestro) read 0–1023 for 0–5 V.
pub const MAX_ANALOG_INPUT: u16 = 1023;
/// Only channels 0–11 are analog inputs on the Mini Maestros.
pub const ANALOG_CHANNELS: u8 = 12;
/// Lengths this close outside the calibrated range count as the range's end (floating-point noise).
pub const LENGTH_TOLERANCE: f64 = 1e-9;
/// Largest time value accepted (catches seconds typed into a millisecond key).
const MAX_TIME_MS: u64 = 60_000;

/// A rig file that cannot be used, with the file it came from.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{source_name}: {kind}")]
pub struct RigFileError {
    pub source_name: String,
    pub kind: RigFileErrorKind,
}

/// What is wrong with a rig file. Keys are TOML paths (`legs[2].pulse_max_us`; `legs[0]` is leg 1).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RigFileErrorKind {
    #[error("cannot read the file: {0}")]
    Io(String),
    #[error("line {line}: {message}")]
    Syntax { line: usize, message: String },
    #[error("legs has {found} entries, expected {LEGS} (leg 1 first) or none for the defaults")]
    LegCount { found: usize },
    #[error("{key} = {value} must be {requirement}")]
    OutOfRange { key: String, value: String, requirement: String },
    #[error("{key} = {value} must be above {other_key} = {other_value}")]
    NotAbove { key: String, value: String, other_key: String, other_value: String },
    #[error("{key} = {channel} is also used by {other_key}")]
    ChannelClash { key: String, channel: u8, other_key: String },
    #[error("serial.protocol = \"{found}\" must be \"compact\" or \"pololu\"")]
    UnknownProtocol { found: String },
}

/// A conversion the calibration refuses. Legs are 0-based in the fields, 1-based in the messages.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CalibrationError {
    #[error("there is no leg index {leg} (legs are 0..{LEGS})")]
    NoLeg { leg: usize },
    #[error("leg {}: length {length} m is outside the calibrated stroke [{min}, {max}] m", leg + 1)]
    OutOfStroke { leg: usize, length: f64, min: f64, max: f64 },
    #[error("leg {}: pulse {pulse} is outside the calibrated range [{min}, {max}]", leg + 1)]
    PulseOutOfRange { leg: usize, pulse: Pulse, min: Pulse, max: Pulse },
    #[error("leg {}: speed {m_per_s} m/s is {units:.3} Maestro speed units, outside 1..={MAX_U14}", leg + 1)]
    SpeedNotRepresentable { leg: usize, m_per_s: f64, units: f64 },
    #[error(
        "leg {}: the rig file's calibration {:.4}..{:.4} m does not overlap the model's stroke {:.4}..{:.4} m",
        leg + 1, calibrated[0], calibrated[1], model[0], model[1]
    )]
    StrokeDisjoint { leg: usize, calibrated: [f64; 2], model: [f64; 2] },
}

/// A brake's commanded state. Brakes are fail-safe: de-energised (output low) = locked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BrakeState {
    Locked,
    Released,
}

/// Serial link settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialSettings {
    /// Baud rate. The USB command port ignores it; it matters on the TTL port.
    pub baud: u32,
    /// How long the host waits for each byte of a reply before calling the card silent.
    pub reply_timeout: Duration,
    /// The serial timeout configured on the card (Control Center), or `None` if disabled. The card goes home
    /// (brakes locked) when it hears nothing for this long, so the host must talk more often than that.
    pub card_timeout: Option<Duration>,
    pub protocol: Protocol,
}

/// Brake output levels and timing.
#[derive(Debug, Clone, PartialEq)]
pub struct BrakeSettings {
    /// Target that energises the coil (releases the joint): at least 6000 drives the output high.
    pub release_target: Pulse,
    /// Target that de-energises the coil (locks the joint): below 6000 drives the output low.
    pub lock_target: Pulse,
    /// Time from "output low" until the brake holds (assumption until measured on the rig).
    pub engage_time: Duration,
    /// Time from "output high" until the joint is free (assumption until measured on the rig).
    pub release_time: Duration,
}

/// Motion settings shared by the actuators.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionSettings {
    /// Added to every computed travel time before the actuators are taken to stand still.
    pub settle_margin: Duration,
    /// Set Acceleration value for the actuator channels, (0.25 µs)/(10 ms)/(80 ms), 0 = unlimited, max 255.
    pub acceleration: u16,
}

/// Position feedback of one actuator: the potentiometer of a feedback linear servo on an analog input.
#[derive(Debug, Clone, PartialEq)]
pub struct Feedback {
    /// An analog input channel (0–11).
    pub channel: u8,
    /// Reading (0–1023) at the stroke minimum and at the stroke maximum; linear between.
    pub raw_at_min: u16,
    pub raw_at_max: u16,
}

/// One leg: its channels and its length↔pulse calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct LegCalibration {
    pub actuator_channel: u8,
    pub brake_channel: u8,
    /// Pulse at the stroke minimum (fully retracted) and at the stroke maximum (fully extended).
    pub pulse_min: Pulse,
    pub pulse_max: Pulse,
    /// Leg lengths (metres) at `pulse_min` and `pulse_max`.
    pub length_min: f64,
    pub length_max: f64,
    /// The actuator's real speed, m/s: sets the card's Set Speed and the travel times.
    pub speed: f64,
    pub feedback: Option<Feedback>,
}

/// The rig file, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct RigFile {
    pub serial: SerialSettings,
    pub brakes: BrakeSettings,
    pub motion: MotionSettings,
    pub legs: [LegCalibration; LEGS],
}

impl Default for RigFile {
    /// SPEC §6: actuators on 0–3, brakes on 4–7, 1000–2000 µs over the built-in stroke, release 8000 / lock
    /// 4000, compact protocol.
    fn default() -> Self {
        RigFile {
            serial: SerialSettings {
                baud: 115_200,
                reply_timeout: Duration::from_millis(100),
                card_timeout: Some(Duration::from_millis(500)),
                protocol: Protocol::Compact,
            },
            brakes: BrakeSettings {
                release_target: qus(8000),
                lock_target: qus(4000),
                engage_time: Duration::from_millis(50),
                release_time: Duration::from_millis(50),
            },
            motion: MotionSettings { settle_margin: Duration::from_millis(200), acceleration: 0 },
            legs: std::array::from_fn(default_leg),
        }
    }
}

fn default_leg(index: usize) -> LegCalibration {
    LegCalibration {
        actuator_channel: index as u8,
        brake_channel: (LEGS + index) as u8,
        pulse_min: qus(4000),
        pulse_max: qus(8000),
        length_min: DEFAULT_STROKE[0],
        length_max: DEFAULT_STROKE[1],
        speed: DEFAULT_ACTUATOR_SPEED,
        feedback: None,
    }
}

/// A default pulse (known to fit 14 bits).
fn qus(quarter_us: u16) -> Pulse {
    Pulse::from_quarter_micros(quarter_us).expect("a 14-bit default")
}

// ---- The file as written: every key optional. ----

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    serial: Option<RawSerial>,
    brakes: Option<RawBrakes>,
    motion: Option<RawMotion>,
    legs: Option<Vec<RawLeg>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSerial {
    baud: Option<u32>,
    reply_timeout_ms: Option<u64>,
    card_timeout_ms: Option<u64>,
    protocol: Option<String>,
    device_number: Option<u8>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBrakes {
    release_target: Option<u16>,
    lock_target: Option<u16>,
    engage_time_ms: Option<u64>,
    release_time_ms: Option<u64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMotion {
    settle_margin_ms: Option<u64>,
    acceleration: Option<u16>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLeg {
    actuator_channel: Option<u8>,
    brake_channel: Option<u8>,
    pulse_min_us: Option<f64>,
    pulse_max_us: Option<f64>,
    length_min_m: Option<f64>,
    length_max_m: Option<f64>,
    speed_m_per_s: Option<f64>,
    feedback: Option<RawFeedback>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFeedback {
    channel: u8,
    raw_at_min: u16,
    raw_at_max: u16,
}

fn out_of_range(key: &str, value: impl ToString, requirement: &str) -> RigFileErrorKind {
    RigFileErrorKind::OutOfRange {
        key: key.to_string(),
        value: value.to_string(),
        requirement: requirement.to_string(),
    }
}

fn time_ms(key: &str, value: Option<u64>, default: Duration) -> Result<Duration, RigFileErrorKind> {
    match value {
        None => Ok(default),
        Some(ms) if ms <= MAX_TIME_MS => Ok(Duration::from_millis(ms)),
        Some(ms) => Err(out_of_range(key, ms, &format!("at most {MAX_TIME_MS} ms"))),
    }
}

fn positive_time_ms(key: &str, value: Option<u64>, default: Duration) -> Result<Duration, RigFileErrorKind> {
    let t = time_ms(key, value, default)?;
    if t.is_zero() {
        return Err(out_of_range(key, 0, "above 0 ms"));
    }
    Ok(t)
}

impl RawSerial {
    fn validate(self, d: SerialSettings) -> Result<SerialSettings, RigFileErrorKind> {
        let baud = self.baud.unwrap_or(d.baud);
        if baud == 0 {
            return Err(out_of_range("serial.baud", 0, "above 0"));
        }
        let reply_timeout =
            positive_time_ms("serial.reply_timeout_ms", self.reply_timeout_ms, d.reply_timeout)?;
        // 0 means the card's serial timeout is disabled (as in the Control Center).
        let card_timeout = match self.card_timeout_ms {
            None => d.card_timeout,
            Some(0) => None,
            Some(ms) => Some(time_ms("serial.card_timeout_ms", Some(ms), Duration::ZERO)?),
        };
        let device = self.device_number.unwrap_or(super::protocol::DEFAULT_DEVICE_NUMBER);
        if device > MAX_DEVICE_NUMBER {
            return Err(out_of_range("serial.device_number", device, "at most 127"));
        }
        let protocol = match self.protocol.as_deref() {
            // A device number alone does not switch protocols.
            None => d.protocol,
            Some("compact") => Protocol::Compact,
            Some("pololu") => Protocol::Pololu { device },
            Some(other) => return Err(RigFileErrorKind::UnknownProtocol { found: other.to_string() }),
        };
        Ok(SerialSettings { baud, reply_timeout, card_timeout, protocol })
    }
}

fn target(key: &str, value: Option<u16>, default: Pulse) -> Result<Pulse, RigFileErrorKind> {
    match value {
        None => Ok(default),
        Some(v) => Pulse::from_quarter_micros(v).map_err(|_| out_of_range(key, v, "at most 16383")),
    }
}

impl RawBrakes {
    fn validate(self, d: BrakeSettings) -> Result<BrakeSettings, RigFileErrorKind> {
        let release_target = target("brakes.release_target", self.release_target, d.release_target)?;
        if !release_target.is_output_high() {
            let requirement = format!("at least {OUTPUT_HIGH_THRESHOLD} (the output-high level)");
            return Err(out_of_range("brakes.release_target", release_target.quarter_micros(), &requirement));
        }
        let lock_target = target("brakes.lock_target", self.lock_target, d.lock_target)?;
        if lock_target.is_output_high() {
            let requirement = format!("below {OUTPUT_HIGH_THRESHOLD} (the output-low level)");
            return Err(out_of_range("brakes.lock_target", lock_target.quarter_micros(), &requirement));
        }
        Ok(BrakeSettings {
            release_target,
            lock_target,
            engage_time: time_ms("brakes.engage_time_ms", self.engage_time_ms, d.engage_time)?,
            release_time: time_ms("brakes.release_time_ms", self.release_time_ms, d.release_time)?,
        })
    }
}

impl RawMotion {
    fn validate(self, d: MotionSettings) -> Result<MotionSettings, RigFileErrorKind> {
        let acceleration = self.acceleration.unwrap_or(d.acceleration);
        if acceleration > 255 {
            return Err(out_of_range("motion.acceleration", acceleration, "at most 255"));
        }
        Ok(MotionSettings {
            settle_margin: time_ms("motion.settle_margin_ms", self.settle_margin_ms, d.settle_margin)?,
            acceleration,
        })
    }
}

fn pulse_us(key: &str, value: Option<f64>, default: Pulse) -> Result<Pulse, RigFileErrorKind> {
    match value {
        None => Ok(default),
        // A servo pulse of 0 would mean "off"; real servo ranges start well above 0.
        Some(us) if us > 0.0 => {
            Pulse::from_micros(us).map_err(|_| out_of_range(key, us, "at most 4095.75 µs"))
        }
        Some(us) => Err(out_of_range(key, us, "above 0 µs")),
    }
}

fn length_m(key: &str, value: Option<f64>, default: f64) -> Result<f64, RigFileErrorKind> {
    match value {
        None => Ok(default),
        Some(m) if m.is_finite() && m > 0.0 => Ok(m),
        Some(m) => Err(out_of_range(key, m, "a length above 0 m")),
    }
}

fn not_above(key: String, value: impl ToString, other_key: &str, other: impl ToString) -> RigFileErrorKind {
    RigFileErrorKind::NotAbove {
        key,
        value: value.to_string(),
        other_key: other_key.to_string(),
        other_value: other.to_string(),
    }
}

impl RawLeg {
    fn validate(self, index: usize) -> Result<LegCalibration, RigFileErrorKind> {
        let d = default_leg(index);
        let key = |name: &str| format!("legs[{index}].{name}");
        let actuator_channel = channel(&key("actuator_channel"), self.actuator_channel, d.actuator_channel)?;
        let brake_channel = channel(&key("brake_channel"), self.brake_channel, d.brake_channel)?;
        let pulse_min = pulse_us(&key("pulse_min_us"), self.pulse_min_us, d.pulse_min)?;
        let pulse_max = pulse_us(&key("pulse_max_us"), self.pulse_max_us, d.pulse_max)?;
        if pulse_max <= pulse_min {
            return Err(not_above(
                key("pulse_max_us"),
                pulse_max.micros(),
                "pulse_min_us",
                pulse_min.micros(),
            ));
        }
        let length_min = length_m(&key("length_min_m"), self.length_min_m, d.length_min)?;
        let length_max = length_m(&key("length_max_m"), self.length_max_m, d.length_max)?;
        if length_max <= length_min {
            return Err(not_above(key("length_max_m"), length_max, "length_min_m", length_min));
        }
        let speed = self.speed_m_per_s.unwrap_or(d.speed);
        if !(speed.is_finite() && speed > 0.0) {
            return Err(out_of_range(&key("speed_m_per_s"), speed, "a speed above 0 m/s"));
        }
        let feedback = self.feedback.map(|f| f.validate(&key("feedback"))).transpose()?;
        let leg = LegCalibration {
            actuator_channel,
            brake_channel,
            pulse_min,
            pulse_max,
            length_min,
            length_max,
            speed,
            feedback,
        };
        // The card's Set Speed must be able to express the speed (0 would mean "unlimited").
        if let Err(CalibrationError::SpeedNotRepresentable { units, .. }) = leg.speed_units(speed, index) {
            let requirement =
                format!("1 to {MAX_U14} Maestro speed units with this calibration, not {units:.3}");
            return Err(out_of_range(&key("speed_m_per_s"), speed, &requirement));
        }
        Ok(leg)
    }
}

impl RawFeedback {
    fn validate(self, key: &str) -> Result<Feedback, RigFileErrorKind> {
        if self.channel >= ANALOG_CHANNELS {
            let requirement = format!("an analog input channel (0 to {})", ANALOG_CHANNELS - 1);
            return Err(out_of_range(&format!("{key}.channel"), self.channel, &requirement));
        }
        for (name, raw) in [("raw_at_min", self.raw_at_min), ("raw_at_max", self.raw_at_max)] {
            if raw > MAX_ANALOG_INPUT {
                return Err(out_of_range(&format!("{key}.{name}"), raw, "at most 1023"));
            }
        }
        if self.raw_at_min == self.raw_at_max {
            let requirement = format!("different from raw_at_min = {}", self.raw_at_min);
            return Err(out_of_range(&format!("{key}.raw_at_max"), self.raw_at_max, &requirement));
        }
        Ok(Feedback { channel: self.channel, raw_at_min: self.raw_at_min, raw_at_max: self.raw_at_max })
    }
}

fn channel(key: &str, value: Option<u8>, default: u8) -> Result<u8, RigFileErrorKind> {
    let c = value.unwrap_or(default);
    if c >= MAX_CHANNELS {
        return Err(out_of_range(key, c, &format!("a channel from 0 to {}", MAX_CHANNELS - 1)));
    }
    Ok(c)
}

/// Every channel in use, with its key; no two may share a channel.
fn check_channels(legs: &[LegCalibration; LEGS]) -> Result<(), RigFileErrorKind> {
    let mut used: Vec<(u8, String)> = Vec::new();
    for (i, leg) in legs.iter().enumerate() {
        let mut mine = vec![
            (leg.actuator_channel, format!("legs[{i}].actuator_channel")),
            (leg.brake_channel, format!("legs[{i}].brake_channel")),
        ];
        if let Some(f) = &leg.feedback {
            mine.push((f.channel, format!("legs[{i}].feedback.channel")));
        }
        for (channel, key) in mine {
            if let Some((_, other_key)) = used.iter().find(|(c, _)| *c == channel) {
                return Err(RigFileErrorKind::ChannelClash { key, channel, other_key: other_key.clone() });
            }
            used.push((channel, key));
        }
    }
    Ok(())
}

/// The 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

impl RawFile {
    fn validate(self) -> Result<RigFile, RigFileErrorKind> {
        let d = RigFile::default();
        let legs = match self.legs {
            None => d.legs,
            Some(raw) if raw.len() == LEGS => {
                let mut legs = Vec::with_capacity(LEGS);
                for (i, leg) in raw.into_iter().enumerate() {
                    legs.push(leg.validate(i)?);
                }
                legs.try_into().expect("LEGS entries")
            }
            Some(raw) => return Err(RigFileErrorKind::LegCount { found: raw.len() }),
        };
        check_channels(&legs)?;
        Ok(RigFile {
            serial: self.serial.unwrap_or_default().validate(d.serial)?,
            brakes: self.brakes.unwrap_or_default().validate(d.brakes)?,
            motion: self.motion.unwrap_or_default().validate(d.motion)?,
            legs,
        })
    }
}

impl RigFile {
    /// Parses and validates a rig file; `source_name` (usually the path) prefixes every error message.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<RigFile, RigFileError> {
        let wrap = |kind| RigFileError { source_name: source_name.to_string(), kind };
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(1, |s| line_of(text, s.start));
            // toml's message can span lines (it quotes the source); keep the first, we give the line number.
            let message = e.message().lines().next().unwrap_or("invalid TOML").trim().to_string();
            wrap(RigFileErrorKind::Syntax { line, message })
        })?;
        raw.validate().map_err(wrap)
    }

    /// Reads and validates a rig file from disk.
    pub fn load(path: &std::path::Path) -> Result<RigFile, RigFileError> {
        let name = path.display().to_string();
        let text = crate::fsutil::read_text(path, crate::fsutil::FileKind::Rig).map_err(|e| {
            RigFileError { source_name: name.clone(), kind: RigFileErrorKind::Io(e.to_string()) }
        })?;
        Self::from_toml_str(&text, &name)
    }

    fn leg(&self, leg: usize) -> Result<&LegCalibration, CalibrationError> {
        self.legs.get(leg).ok_or(CalibrationError::NoLeg { leg })
    }

    /// The pulse that puts leg `leg` (0-based) at `metres`. Lengths outside the calibrated stroke are refused.
    pub fn length_to_pulse(&self, leg: usize, metres: f64) -> Result<Pulse, CalibrationError> {
        let c = self.leg(leg)?;
        let (min, max) = (c.length_min, c.length_max);
        if !(metres >= min - LENGTH_TOLERANCE && metres <= max + LENGTH_TOLERANCE) {
            return Err(CalibrationError::OutOfStroke { leg, length: metres, min, max });
        }
        let fraction = ((metres - min) / (max - min)).clamp(0.0, 1.0);
        let micros = c.pulse_min.micros() + fraction * (c.pulse_max.micros() - c.pulse_min.micros());
        Ok(Pulse::from_micros(micros).expect("between two valid pulses"))
    }

    /// The length of leg `leg` that `pulse` stands for. Pulses outside the calibrated range (including
    /// [`Pulse::OFF`], a channel sending nothing) are refused.
    pub fn pulse_to_length(&self, leg: usize, pulse: Pulse) -> Result<f64, CalibrationError> {
        let c = self.leg(leg)?;
        if pulse < c.pulse_min || pulse > c.pulse_max {
            return Err(CalibrationError::PulseOutOfRange { leg, pulse, min: c.pulse_min, max: c.pulse_max });
        }
        let fraction =
            (pulse.micros() - c.pulse_min.micros()) / (c.pulse_max.micros() - c.pulse_min.micros());
        Ok(c.length_min + fraction * (c.length_max - c.length_min))
    }

    /// The Set Speed value for leg `leg` moving at `m_per_s`: (0.25 µs)/(10 ms), rounded down so that the card's
    /// ramp is never faster than asked (the actuator then follows the ramp). A speed that rounds to 0 (which
    /// the card reads as "unlimited") or beyond 14 bits is refused.
    pub fn speed_to_maestro(&self, m_per_s: f64, leg: usize) -> Result<u16, CalibrationError> {
        self.leg(leg)?.speed_units(m_per_s, leg)
    }

    /// How long leg `leg` needs to travel from `from_m` to `to_m` and settle: the slower of the actuator's real
    /// speed and the card's ramp (Set Speed rounds down), plus the settle margin.
    pub fn travel_time(&self, leg: usize, from_m: f64, to_m: f64) -> Result<Duration, CalibrationError> {
        let secs = (to_m - from_m).abs() / self.effective_speed(leg)?;
        Ok(Duration::from_secs_f64(secs) + self.motion.settle_margin)
    }

    /// The speed leg `leg` really moves at, m/s: the slower of the actuator's real speed and the card's ramp
    /// (Set Speed rounds down). Anything that drives the leg faster leaves the actuator behind.
    pub fn effective_speed(&self, leg: usize) -> Result<f64, CalibrationError> {
        let c = self.leg(leg)?;
        Ok(c.speed.min(c.ramp_speed(c.speed_units(c.speed, leg)?)))
    }

    /// The travel time over the whole stroke: the wait when where the actuator stands is not known.
    pub fn full_stroke_time(&self, leg: usize) -> Result<Duration, CalibrationError> {
        let c = self.leg(leg)?;
        self.travel_time(leg, c.length_min, c.length_max)
    }

    /// The length a feedback reading stands for (`None` if the leg has no feedback). Not clamped: a reading a
    /// little beyond the calibration is what the sensor says.
    pub fn feedback_to_length(&self, leg: usize, raw: u16) -> Result<Option<f64>, CalibrationError> {
        let c = self.leg(leg)?;
        Ok(c.feedback.as_ref().map(|f| {
            let fraction = (f64::from(raw) - f64::from(f.raw_at_min))
                / (f64::from(f.raw_at_max) - f64::from(f.raw_at_min));
            c.length_min + fraction * (c.length_max - c.length_min)
        }))
    }

    /// The target for a brake state.
    pub fn brake_target(&self, state: BrakeState) -> Pulse {
        match state {
            BrakeState::Locked => self.brakes.lock_target,
            BrakeState::Released => self.brakes.release_target,
        }
    }

    pub fn actuator_channels(&self) -> [u8; LEGS] {
        std::array::from_fn(|i| self.legs[i].actuator_channel)
    }

    pub fn brake_channels(&self) -> [u8; LEGS] {
        std::array::from_fn(|i| self.legs[i].brake_channel)
    }
}

impl LegCalibration {
    /// Quarter-microseconds per metre of leg length.
    fn quarter_us_per_metre(&self) -> f64 {
        f64::from(self.pulse_max.quarter_micros() - self.pulse_min.quarter_micros())
            / (self.length_max - self.length_min)
    }

    fn speed_units(&self, m_per_s: f64, leg: usize) -> Result<u16, CalibrationError> {
        // One unit is a quarter-µs per 10 ms.
        let units = m_per_s * self.quarter_us_per_metre() * 0.01;
        // The small allowance keeps an exact value (0.02 m/s → 8.0) from flooring to 7.999… → 7.
        let floored = (units + 1e-9).floor();
        if !(1.0..=f64::from(MAX_U14)).contains(&floored) {
            return Err(CalibrationError::SpeedNotRepresentable { leg, m_per_s, units });
        }
        Ok(floored as u16)
    }

    /// The leg speed (m/s) of the card's ramp at `units` of Set Speed.
    fn ramp_speed(&self, units: u16) -> f64 {
        f64::from(units) * 100.0 / self.quarter_us_per_metre()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;

    const EXAMPLE: &str = include_str!("../../../rig.example.toml");

    fn error(text: &str) -> (RigFileErrorKind, String) {
        let e = RigFile::from_toml_str(text, "rig.toml").expect_err("the file must be refused");
        let msg = e.to_string();
        assert!(msg.starts_with("rig.toml: "), "names the file: {msg}");
        assert!(!msg.contains('\n'), "one line: {msg}");
        (e.kind, msg)
    }

    #[test]
    fn the_example_file_parses_to_the_defaults() {
        assert_eq!(RigFile::from_toml_str(EXAMPLE, "rig.example.toml").unwrap(), RigFile::default());
    }

    #[test]
    fn an_empty_file_is_the_defaults() {
        assert_eq!(RigFile::from_toml_str("", "rig.toml").unwrap(), RigFile::default());
    }

    #[test]
    fn defaults_follow_spec_6_and_the_builtin_robot() {
        let rig = RigFile::default();
        assert_eq!(rig.actuator_channels(), [0, 1, 2, 3]);
        assert_eq!(rig.brake_channels(), [4, 5, 6, 7]);
        assert_eq!(rig.brakes.release_target.quarter_micros(), 8000);
        assert_eq!(rig.brakes.lock_target.quarter_micros(), 4000);
        assert_eq!(rig.serial.protocol, Protocol::Compact);
        let model = RobotModel::builtin();
        for (i, leg) in model.legs.iter().enumerate() {
            assert_eq!([rig.legs[i].length_min, rig.legs[i].length_max], leg.stroke, "{}", leg.name);
            assert_eq!(rig.legs[i].speed, leg.speed, "{}", leg.name);
            assert_eq!(rig.length_to_pulse(i, leg.stroke[0]).unwrap().micros(), 1000.0);
            assert_eq!(rig.length_to_pulse(i, leg.stroke[1]).unwrap().micros(), 2000.0);
        }
    }

    #[test]
    fn length_and_pulse_convert_linearly_and_refuse_the_outside() {
        let rig = RigFile::default();
        let mid = (DEFAULT_STROKE[0] + DEFAULT_STROKE[1]) / 2.0;
        assert_eq!(rig.length_to_pulse(1, mid).unwrap().micros(), 1500.0);
        assert!((rig.pulse_to_length(1, Pulse::from_micros(1500.0).unwrap()).unwrap() - mid).abs() < 1e-12);
        assert!(rig.length_to_pulse(0, DEFAULT_STROKE[1] + 1e-12).is_ok(), "float noise at the end is fine");
        assert!(matches!(rig.length_to_pulse(2, 0.40), Err(CalibrationError::OutOfStroke { leg: 2, .. })));
        assert!(matches!(rig.length_to_pulse(0, f64::NAN), Err(CalibrationError::OutOfStroke { .. })));
        assert!(matches!(rig.pulse_to_length(3, Pulse::OFF), Err(CalibrationError::PulseOutOfRange { .. })));
        assert_eq!(rig.length_to_pulse(4, mid), Err(CalibrationError::NoLeg { leg: 4 }));
        let msg = rig.length_to_pulse(2, 0.40).unwrap_err().to_string();
        assert_eq!(msg, "leg 3: length 0.4 m is outside the calibrated stroke [0.2807, 0.3807] m");
    }

    #[test]
    fn round_trip_within_a_quarter_microsecond() {
        let rig = RigFile::default();
        for k in 0..=1000 {
            let d = DEFAULT_STROKE[0] + (DEFAULT_STROKE[1] - DEFAULT_STROKE[0]) * f64::from(k) / 1000.0;
            let back = rig.pulse_to_length(0, rig.length_to_pulse(0, d).unwrap()).unwrap();
            // A quarter-µs is 0.1 m / 4000 = 25 µm; rounding costs at most half of it.
            assert!((back - d).abs() <= 12.5e-6 + 1e-12, "{d} -> {back}");
        }
    }

    proptest::proptest! {
        /// Any valid calibration maps its stroke into its pulse range and back within half a quarter-µs.
        #[test]
        fn any_calibration_round_trips(
            pulse_min in 500.0f64..1500.0,
            span_us in 100.0f64..2000.0,
            length_min in 0.05f64..1.0,
            span_m in 0.01f64..0.5,
            fraction in 0.0f64..=1.0,
        ) {
            let text = format!(
                "[[legs]]\npulse_min_us = {pulse_min}\npulse_max_us = {}\nlength_min_m = {length_min}\n\
                 length_max_m = {}\nspeed_m_per_s = {span_m}\n[[legs]]\n[[legs]]\n[[legs]]\n",
                pulse_min + span_us,
                length_min + span_m
            );
            let rig = RigFile::from_toml_str(&text, "rig.toml").unwrap();
            let c = &rig.legs[0];
            let d = c.length_min + fraction * (c.length_max - c.length_min);
            let p = rig.length_to_pulse(0, d).unwrap();
            proptest::prop_assert!(c.pulse_min <= p && p <= c.pulse_max);
            let back = rig.pulse_to_length(0, p).unwrap();
            let quarters = f64::from(c.pulse_max.quarter_micros() - c.pulse_min.quarter_micros());
            let half_quarter_in_m = (c.length_max - c.length_min) / quarters / 2.0;
            proptest::prop_assert!((back - d).abs() <= half_quarter_in_m + 1e-12, "{} -> {} -> {}", d, p, back);
        }
    }

    #[test]
    fn speeds_convert_to_maestro_units() {
        let rig = RigFile::default();
        // 4000 quarter-µs over 0.1 m, 0.02 m/s → 800 quarter-µs/s → 8 per 10 ms.
        assert_eq!(rig.speed_to_maestro(0.02, 0).unwrap(), 8);
        assert_eq!(rig.speed_to_maestro(0.0299, 0).unwrap(), 11, "rounded down");
        assert!(matches!(
            rig.speed_to_maestro(0.001, 0),
            Err(CalibrationError::SpeedNotRepresentable { .. })
        ));
        assert!(rig.speed_to_maestro(f64::NAN, 0).is_err());
        assert!(rig.speed_to_maestro(-0.02, 0).is_err());
        // Full stroke at 0.02 m/s is 5 s, plus the margin.
        assert_eq!(rig.full_stroke_time(0).unwrap(), Duration::from_secs(5) + rig.motion.settle_margin);
    }

    #[test]
    fn travel_time_uses_the_slower_of_card_and_actuator() {
        let mut rig = RigFile::default();
        rig.legs[0].speed = 0.0299; // the card's ramp: 11 units = 0.0275 m/s
        let t = rig.travel_time(0, 0.30, 0.33).unwrap() - rig.motion.settle_margin;
        assert!((t.as_secs_f64() - 0.03 / 0.0275).abs() < 1e-6, "{t:?}");
    }

    #[test]
    fn feedback_maps_linearly() {
        let text = "[[legs]]\nfeedback = { channel = 8, raw_at_min = 100, raw_at_max = 900 }\n[[legs]]\n[[legs]]\n[[legs]]\n";
        let rig = RigFile::from_toml_str(text, "rig.toml").unwrap();
        assert_eq!(rig.feedback_to_length(0, 100).unwrap(), Some(DEFAULT_STROKE[0]));
        assert!((rig.feedback_to_length(0, 500).unwrap().unwrap() - 0.3307).abs() < 1e-12);
        assert_eq!(rig.feedback_to_length(1, 500).unwrap(), None);
    }

    #[test]
    fn one_leg_can_be_overridden_alone() {
        let text = "[[legs]]\n[[legs]]\n[[legs]]\npulse_min_us = 1100\npulse_max_us = 1900\n[[legs]]\n";
        let rig = RigFile::from_toml_str(text, "rig.toml").unwrap();
        assert_eq!(rig.legs[2].pulse_min.micros(), 1100.0);
        assert_eq!(rig.legs[2].actuator_channel, 2, "the other keys keep the leg's defaults");
        assert_eq!(rig.legs[3], RigFile::default().legs[3]);
    }

    #[test]
    fn the_pololu_protocol_takes_the_device_number() {
        let rig =
            RigFile::from_toml_str("[serial]\nprotocol = \"pololu\"\ndevice_number = 5\n", "r").unwrap();
        assert_eq!(rig.serial.protocol, Protocol::Pololu { device: 5 });
        let rig = RigFile::from_toml_str("[serial]\nprotocol = \"pololu\"\n", "r").unwrap();
        assert_eq!(rig.serial.protocol, Protocol::Pololu { device: 12 });
        let rig = RigFile::from_toml_str("[serial]\ncard_timeout_ms = 0\n", "r").unwrap();
        assert_eq!(rig.serial.card_timeout, None, "0 = disabled");
    }

    fn legs_with(leg2: &str) -> String {
        format!("[[legs]]\n[[legs]]\n[[legs]]\n{leg2}\n[[legs]]\n")
    }

    #[test]
    fn every_bad_value_is_named() {
        let (kind, msg) = error(&legs_with("pulse_max_us = 900"));
        assert!(matches!(kind, RigFileErrorKind::NotAbove { .. }));
        assert_eq!(msg, "rig.toml: legs[2].pulse_max_us = 900 must be above pulse_min_us = 1000");
        let cases = [
            (
                legs_with("length_max_m = 0.2"),
                "legs[2].length_max_m = 0.2 must be above length_min_m = 0.2807",
            ),
            (legs_with("length_min_m = -1.0"), "legs[2].length_min_m = -1 must be a length above 0 m"),
            (legs_with("length_min_m = nan"), "legs[2].length_min_m = NaN must be a length above 0 m"),
            (legs_with("pulse_min_us = 5000.0"), "legs[2].pulse_min_us = 5000 must be at most 4095.75 µs"),
            (legs_with("pulse_min_us = 0"), "legs[2].pulse_min_us = 0 must be above 0 µs"),
            (legs_with("speed_m_per_s = 0"), "legs[2].speed_m_per_s = 0 must be a speed above 0 m/s"),
            (
                legs_with("actuator_channel = 24"),
                "legs[2].actuator_channel = 24 must be a channel from 0 to 23",
            ),
            (
                legs_with("brake_channel = 0"),
                "legs[2].brake_channel = 0 is also used by legs[0].actuator_channel",
            ),
            (
                legs_with("feedback = { channel = 12, raw_at_min = 0, raw_at_max = 1023 }"),
                "legs[2].feedback.channel = 12 must be an analog input channel (0 to 11)",
            ),
            (
                legs_with("feedback = { channel = 9, raw_at_min = 0, raw_at_max = 2000 }"),
                "legs[2].feedback.raw_at_max = 2000 must be at most 1023",
            ),
            (
                legs_with("feedback = { channel = 9, raw_at_min = 7, raw_at_max = 7 }"),
                "legs[2].feedback.raw_at_max = 7 must be different from raw_at_min = 7",
            ),
            ("[brakes]\nrelease_target = 5999".into(), "brakes.release_target = 5999 must be at least 6000"),
            ("[brakes]\nlock_target = 6000".into(), "brakes.lock_target = 6000 must be below 6000"),
            ("[brakes]\nlock_target = 20000".into(), "brakes.lock_target = 20000 must be at most 16383"),
            (
                "[brakes]\nengage_time_ms = 120000".into(),
                "brakes.engage_time_ms = 120000 must be at most 60000 ms",
            ),
            ("[motion]\nacceleration = 300".into(), "motion.acceleration = 300 must be at most 255"),
            ("[serial]\nbaud = 0".into(), "serial.baud = 0 must be above 0"),
            ("[serial]\nreply_timeout_ms = 0".into(), "serial.reply_timeout_ms = 0 must be above 0 ms"),
            ("[serial]\ndevice_number = 200".into(), "serial.device_number = 200 must be at most 127"),
            (
                "[serial]\nprotocol = \"fast\"".into(),
                "serial.protocol = \"fast\" must be \"compact\" or \"pololu\"",
            ),
            ("[[legs]]\n[[legs]]\n".into(), "legs has 2 entries, expected 4"),
        ];
        for (text, expected) in cases {
            let (_, msg) = error(&text);
            assert!(msg.contains(expected), "{text:?}\n  gave {msg}\n  expected {expected}");
        }
    }

    #[test]
    fn a_speed_the_card_cannot_express_is_refused() {
        let (_, msg) = error(&legs_with("speed_m_per_s = 0.001"));
        assert!(
            msg.contains("legs[2].speed_m_per_s = 0.001 must be 1 to 16383 Maestro speed units"),
            "{msg}"
        );
    }

    #[test]
    fn syntax_errors_and_unknown_keys_give_the_line() {
        let (kind, msg) = error("[serial]\nbaud = 9600\nbuad = 9600\n");
        assert!(matches!(kind, RigFileErrorKind::Syntax { line: 3, .. }), "{msg}");
        assert!(msg.contains("buad"), "{msg}");
        let (kind, _) = error("[brakes]\nengage_time_ms = -5\n");
        assert!(matches!(kind, RigFileErrorKind::Syntax { line: 2, .. }));
        let (kind, _) = error("[serial\n");
        assert!(matches!(kind, RigFileErrorKind::Syntax { line: 1, .. }));
    }

    #[test]
    fn load_names_a_missing_file() {
        let e = RigFile::load(std::path::Path::new("/nonexistent/rig.toml")).unwrap_err();
        assert!(matches!(e.kind, RigFileErrorKind::Io(_)));
        assert!(e.to_string().starts_with("/nonexistent/rig.toml: cannot read the file"));
    }
}
