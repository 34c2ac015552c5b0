//! The rig file as written (TOML): every key optional, each checked into the validated calibration
//! ([`super::RigFile`]) with an error that names the key and the rule it breaks. Knows the TOML schema and the
//! value ranges; nothing of what the values are used for.

use super::*;
use serde::Deserialize;

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFile {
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
    pulses_off_stops_actuator: Option<bool>,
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
        let device = self.device_number.unwrap_or(super::super::protocol::DEFAULT_DEVICE_NUMBER);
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
            pulses_off_stops_actuator: self.pulses_off_stops_actuator.unwrap_or(d.pulses_off_stops_actuator),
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
pub(super) fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

impl RawFile {
    pub(super) fn validate(self) -> Result<RigFile, RigFileErrorKind> {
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
