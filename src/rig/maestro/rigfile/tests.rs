//! The rig file's parsing, validation and conversions.

use super::*;
use crate::model::RobotModel;

const EXAMPLE: &str = include_str!("../../../../rig.example.toml");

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
        assert_eq!([rig.legs[i].length_min, rig.legs[i].length_max], leg.stroke.to_array(), "{}", leg.name);
        assert_eq!(rig.legs[i].speed, leg.speed, "{}", leg.name);
        assert_eq!(rig.length_to_pulse(i, leg.stroke.min).unwrap().micros(), 1000.0);
        assert_eq!(rig.length_to_pulse(i, leg.stroke.max).unwrap().micros(), 2000.0);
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
    assert!(matches!(rig.speed_to_maestro(0.001, 0), Err(CalibrationError::SpeedNotRepresentable { .. })));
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
    let rig = RigFile::from_toml_str("[serial]\nprotocol = \"pololu\"\ndevice_number = 5\n", "r").unwrap();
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
        (legs_with("length_max_m = 0.2"), "legs[2].length_max_m = 0.2 must be above length_min_m = 0.2807"),
        (legs_with("length_min_m = -1.0"), "legs[2].length_min_m = -1 must be a length above 0 m"),
        (legs_with("length_min_m = nan"), "legs[2].length_min_m = NaN must be a length above 0 m"),
        (legs_with("pulse_min_us = 5000.0"), "legs[2].pulse_min_us = 5000 must be at most 4095.75 µs"),
        (legs_with("pulse_min_us = 0"), "legs[2].pulse_min_us = 0 must be above 0 µs"),
        (legs_with("speed_m_per_s = 0"), "legs[2].speed_m_per_s = 0 must be a speed above 0 m/s"),
        (legs_with("actuator_channel = 24"), "legs[2].actuator_channel = 24 must be a channel from 0 to 23"),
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
    assert!(msg.contains("legs[2].speed_m_per_s = 0.001 must be 1 to 16383 Maestro speed units"), "{msg}");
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
