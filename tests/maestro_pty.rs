//! The Maestro driver against the emulated card on a real pseudo-terminal, opened through `serialport` as
//! on the rig.

mod common;

use common::maestro_emulator::{Decoded, Emulator, Framing, PROTOCOL_ERROR, Parser, brake_outputs_over_time};
use common::maestro_monitor::{Monitor, pulse_polyline};
use proptest::prelude::*;
use rbrps::rig::maestro::protocol::{Command, MaestroErrors, Protocol, Pulse};
use rbrps::rig::maestro::{ActuatorHold, BrakeState, Maestro, MaestroError, RigFile};
use std::io::Write;
use std::time::{Duration, Instant};

const TIMEOUT: Duration = Duration::from_millis(200);
/// Far beyond any timeout here: only there to turn a hang into a failure.
const HANG: Duration = Duration::from_secs(5);

fn q(quarter_us: u16) -> Pulse {
    Pulse::from_quarter_micros(quarter_us).unwrap()
}

fn open(emu: &Emulator) -> Maestro<Box<dyn serialport::SerialPort>> {
    Maestro::open(emu.path_str(), 115_200, TIMEOUT).expect("the pty opens as a serial port")
}

/// Polls `f` until it holds (at most [`HANG`]).
fn eventually(what: &str, mut f: impl FnMut() -> bool) {
    let start = Instant::now();
    while !f() {
        assert!(start.elapsed() < HANG, "never happened: {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn raw_bytes(emu: &Emulator) -> Vec<Vec<u8>> {
    emu.log().into_iter().map(|r| r.packet.bytes).collect()
}

#[test]
fn startup_sends_the_documented_sequence() {
    let emu = Emulator::start();
    emu.set_position(0, 6000);
    emu.set_position(1, 5000);
    // Channel 2 is not driven (power-up with home mode "Off"): it reports 0.
    emu.set_position(3, 7000);
    emu.set_errors(PROTOCOL_ERROR | MaestroErrors::SERIAL_SIGNAL);
    let rig = RigFile::default();
    let mut m = open(&emu);
    let report = m.startup(&rig).expect("start-up against a healthy card");

    assert_eq!(report.errors, MaestroErrors(0x11));
    assert_eq!(report.errors.names(), ["serial signal error", "serial protocol error"]);
    assert_eq!(emu.errors(), 0, "Get Errors cleared the register");
    assert_eq!(
        report.actuators,
        [
            ActuatorHold::Held(q(6000)),
            ActuatorHold::Held(q(5000)),
            ActuatorHold::Off,
            ActuatorHold::Held(q(7000))
        ]
    );
    assert_eq!(report.feedback, [None; 4]);
    // Brakes low at once; the line drained; the probe: brakes low again, Get Errors, each brake read back.
    let brakes = Decoded::SetMultipleTargets { first_channel: 4, targets: vec![4000; 4] };
    let mut expected = vec![brakes.clone(), brakes, Decoded::GetErrors];
    expected.extend((4..8).map(|channel| Decoded::GetPosition { channel }));
    for channel in 0..4 {
        expected.push(Decoded::SetSpeed { channel, speed: 8 });
        expected.push(Decoded::SetAcceleration { channel, acceleration: 0 });
    }
    expected.extend((0..4).map(|channel| Decoded::GetPosition { channel }));
    // Channels 0, 1, 3 are not a contiguous block: one Set Target each; channel 2 is left alone.
    expected.push(Decoded::SetTarget { channel: 0, target: 6000 });
    expected.push(Decoded::SetTarget { channel: 1, target: 5000 });
    expected.push(Decoded::SetTarget { channel: 3, target: 7000 });
    assert_eq!(emu.wait_for_commands(expected.len()), expected);
    assert!(emu.log().iter().all(|r| r.packet.framing == Framing::Compact));
    assert_eq!((emu.target(2), emu.position(2)), (0, 0), "the undriven actuator got no pulses");
}

#[test]
fn set_targets_puts_the_documented_bytes_on_the_wire() {
    let emu = Emulator::start();
    let mut m = open(&emu);
    let rig = RigFile::default();
    let us = |micros| Pulse::from_micros(micros).unwrap();
    m.set_target(2, us(1500.0)).unwrap();
    m.set_targets(3, &[Pulse::OFF, us(1500.0)]).unwrap();
    m.set_actuator_pulses(&rig, [us(1000.0), us(1500.0), us(2000.0), us(1250.0)]).unwrap();
    m.set_speed(5, 140).unwrap();
    m.get_errors().unwrap();
    assert_eq!(
        raw_bytes(&emu),
        [
            vec![0x84, 0x02, 0x70, 0x2E],
            vec![0x9F, 0x02, 0x03, 0x00, 0x00, 0x70, 0x2E],
            vec![0x9F, 0x04, 0x00, 0x20, 0x1F, 0x70, 0x2E, 0x40, 0x3E, 0x08, 0x27],
            vec![0x87, 0x05, 0x0C, 0x01],
            vec![0xA1],
        ]
    );
    assert_eq!([0, 1, 2, 3].map(|c| emu.target(c)), [4000, 6000, 8000, 5000]);
}

#[test]
fn set_lengths_goes_through_the_calibration() {
    let emu = Emulator::start();
    let mut m = open(&emu);
    let rig = RigFile::default();
    m.set_lengths(&rig, [0.2807, 0.3307, 0.3807, 0.3057]).unwrap();
    m.get_errors().unwrap(); // a round trip: the targets have arrived
    assert_eq!([0, 1, 2, 3].map(|c| emu.target(c)), [4000, 6000, 8000, 5000]);
}

#[test]
fn get_position_round_trips_through_the_card() {
    let emu = Emulator::start();
    let mut m = open(&emu);
    for (channel, target) in [(0u8, 4000u16), (1, 6000), (7, 8000), (23, 16383), (5, 1)] {
        m.set_target(channel, q(target)).unwrap();
        assert_eq!(m.get_position(channel).unwrap(), q(target), "channel {channel}");
    }
    emu.set_input(9, 1023);
    assert_eq!(m.read_input(9).unwrap(), 1023);
}

#[test]
fn a_speed_limited_target_ramps_and_holding_stops_it() {
    let emu = Emulator::start();
    emu.set_position(0, 6000);
    let mut m = open(&emu);
    // 1 quarter-µs per 10 ms: 2000 steps to go, 20 s — the test is long done before.
    m.set_speed(0, 1).unwrap();
    m.set_target(0, q(8000)).unwrap();
    assert!(m.get_moving_state().unwrap());
    eventually("the pulse ramps up", || m.get_position(0).unwrap() > q(6000));
    let p = m.get_position(0).unwrap();
    assert!(p < q(8000), "still on its way: {p}");
    let held = m.hold_actuators(&RigFile::default()).unwrap();
    assert!(matches!(held[0], ActuatorHold::Held(h) if h >= p), "{held:?}");
    assert_eq!(held[1..], [ActuatorHold::Off; 3]);
    eventually("the ramp stops at the held pulse", || !m.get_moving_state().unwrap());
    assert!(emu.target(0) < 8000);
}

#[test]
fn the_pololu_protocol_addresses_its_device_number() {
    let emu = Emulator::start();
    let mut m = open(&emu).with_protocol(Protocol::Pololu { device: 12 });
    m.set_target(1, q(6000)).unwrap();
    assert_eq!(m.get_position(1).unwrap(), q(6000));
    assert_eq!(m.get_errors().unwrap(), MaestroErrors(0));
    assert_eq!(raw_bytes(&emu)[0], [0xAA, 0x0C, 0x04, 0x01, 0x70, 0x2E]);
    assert!(emu.log().iter().all(|r| r.packet.framing == Framing::Pololu { device: 12 } && r.applied));

    // Another device number: the card ignores the packets, so the query times out.
    let mut m = m.with_protocol(Protocol::Pololu { device: 13 });
    m.set_target(1, q(4000)).unwrap();
    assert!(matches!(m.get_position(1), Err(MaestroError::Timeout { .. })));
    assert_eq!(emu.target(1), 6000);
    assert!(!emu.log().last().unwrap().applied);
}

#[test]
fn a_silent_card_is_a_timeout() {
    let emu = Emulator::start();
    emu.set_silent(true);
    let mut m = open(&emu);
    let start = Instant::now();
    let e = m.get_errors().unwrap_err();
    assert!(matches!(e, MaestroError::Timeout { received: 0, expected: 2, .. }), "{e}");
    assert!(e.to_string().contains("did not take or answer Get Errors"), "{e}");
    assert!(start.elapsed() < HANG);
    // Start-up stops at the unanswered probe: the brakes are locked, nothing is configured on a card that
    // does not answer.
    let e = m.startup(&RigFile::default()).unwrap_err();
    assert!(
        matches!(e, MaestroError::Timeout { received: 0, expected: 10, .. }) && e.is_link_failure(),
        "{e}"
    );
    let brakes = Decoded::SetMultipleTargets { first_channel: 4, targets: vec![4000; 4] };
    let mut expected = vec![Decoded::GetErrors, brakes.clone(), brakes, Decoded::GetErrors];
    expected.extend((4..8).map(|channel| Decoded::GetPosition { channel }));
    assert_eq!(emu.commands(), expected);
}

#[test]
fn a_card_that_goes_silent_mid_run_times_out() {
    let emu = Emulator::start();
    let mut m = open(&emu);
    assert_eq!(m.get_position(0).unwrap(), Pulse::OFF);
    emu.set_silent(true);
    assert!(matches!(m.get_moving_state(), Err(MaestroError::Timeout { expected: 1, .. })));
}

#[test]
fn a_pty_closed_mid_start_up_is_an_error_not_a_hang() {
    let emu = Emulator::start();
    // The brakes, the probe (brakes, Get Errors, 4 brake positions), 8 speed/acceleration packets; then close
    // on the first actuator's Get Position, unanswered.
    emu.close_after(16);
    let mut m = open(&emu);
    let start = Instant::now();
    let e = m.startup(&RigFile::default()).unwrap_err();
    assert!(e.is_link_failure(), "{e:?}");
    assert!(matches!(e, MaestroError::Disconnected { command: "Get Position", .. }), "{e:?}");
    assert!(start.elapsed() < HANG);
    emu.wait_closed();
    // Everything after is an error value too, reads and writes alike.
    assert!(matches!(m.get_errors(), Err(MaestroError::Disconnected { .. })));
    assert!(matches!(m.set_target(4, q(4000)), Err(MaestroError::Disconnected { .. })));
    assert!(m.shutdown(&RigFile::default()).is_err());
}

#[test]
fn a_closed_pty_is_a_disconnection() {
    let emu = Emulator::start();
    let mut m = open(&emu);
    m.get_errors().unwrap();
    emu.close();
    let e = m.get_position(0).unwrap_err();
    assert!(matches!(e, MaestroError::Disconnected { .. }), "{e:?}");
    assert!(e.to_string().contains("unplugged"), "{e}");
}

#[test]
fn open_refuses_missing_and_busy_ports() {
    let e = Maestro::open("/dev/rbrps-missing-ttyACM9", 115_200, TIMEOUT).unwrap_err();
    assert!(matches!(e, MaestroError::NoSuchDevice { .. }), "{e:?}");
    assert!(e.to_string().contains("/dev/rbrps-missing-ttyACM9"), "{e}");
    let emu = Emulator::start();
    let _first = open(&emu);
    let e = Maestro::open(emu.path_str(), 115_200, TIMEOUT).unwrap_err();
    assert!(matches!(e, MaestroError::Busy { .. }), "{e:?}");
    assert!(e.to_string().contains(emu.path_str()), "{e}");
}

#[test]
fn shutdown_locks_every_brake_and_leaves_the_actuators_their_last_targets() {
    let emu = Emulator::start();
    for c in 0..4 {
        emu.set_position(c, 6000);
    }
    let rig = RigFile::default();
    let mut m = open(&emu);
    m.startup(&rig).unwrap();
    m.set_brakes(&rig, [BrakeState::Released, BrakeState::Released, BrakeState::Locked, BrakeState::Locked])
        .unwrap();
    let targets = [q(6100), q(6200), q(6300), q(6400)];
    m.set_actuator_pulses(&rig, targets).unwrap();
    assert_eq!(m.brake_states(&rig).unwrap()[..2], [BrakeState::Released; 2]);
    let before = emu.log().len();
    let report = m.shutdown(&rig).unwrap();
    // A round trip (Get Position of the brakes): everything before it has reached the card.
    assert_eq!(m.brake_states(&rig).unwrap(), [BrakeState::Locked; 4]);
    assert_eq!(report.targets, targets.map(Some));
    let brakes = brake_outputs_over_time(&emu.log(), &rig.brake_channels());
    let levels: Vec<Vec<bool>> = brakes.iter().map(|s| s.high.clone()).collect();
    assert_eq!(levels, [vec![false; 4], vec![true, true, false, false], vec![false; 4]]);
    // Nothing was read to decide, nothing sent to the actuators: the card ramps on to the last targets.
    let shutdown: Vec<Decoded> = emu.log()[before..].iter().map(|r| r.packet.decoded.clone()).collect();
    assert_eq!(shutdown[0], Decoded::SetMultipleTargets { first_channel: 4, targets: vec![4000; 4] });
    assert!(
        shutdown[1..].iter().all(|d| matches!(d, Decoded::GetPosition { channel: 4..=7 })),
        "{shutdown:?}"
    );
    assert_eq!([0, 1, 2, 3].map(|c| emu.target(c)), [6100, 6200, 6300, 6400]);
}

#[test]
fn the_brake_decoder_sees_the_card_going_home_on_a_garbled_packet() {
    let emu = Emulator::start();
    let rig = RigFile::default();
    let mut m = open(&emu);
    m.set_brakes(&rig, [BrakeState::Released, BrakeState::Locked, BrakeState::Released, BrakeState::Locked])
        .unwrap();
    m.get_errors().unwrap();
    // A Set Target cut short by a Get Errors: the card flags a protocol error and sends every channel home.
    let mut port = m.into_inner();
    port.write_all(&[0x84, 0x05, 0x70, 0xA1]).unwrap();
    let mut reply = [0u8; 2];
    std::io::Read::read_exact(&mut port, &mut reply).unwrap();
    assert_eq!(u16::from_le_bytes(reply), PROTOCOL_ERROR);
    let samples = brake_outputs_over_time(&emu.log(), &rig.brake_channels());
    let levels: Vec<Vec<bool>> = samples.iter().map(|s| s.high.clone()).collect();
    assert_eq!(levels, [vec![true, false, true, false], vec![false; 4]]);
    assert!(matches!(emu.commands()[2], Decoded::Invalid { ref bytes } if bytes == &[0x84, 0x05, 0x70]));
}

#[test]
fn feedback_lengths_come_from_the_analog_inputs() {
    let text = "[[legs]]\nfeedback = { channel = 8, raw_at_min = 100, raw_at_max = 900 }\n[[legs]]\n[[legs]]\n\
                [[legs]]\nfeedback = { channel = 11, raw_at_min = 900, raw_at_max = 100 }\n";
    let rig = RigFile::from_toml_str(text, "rig.toml").unwrap();
    let emu = Emulator::start();
    emu.set_input(8, 500);
    emu.set_input(11, 900);
    let mut m = open(&emu);
    let report = m.startup(&rig).unwrap();
    let [a, b, c, d] = report.feedback;
    assert!((a.unwrap() - 0.3307).abs() < 1e-12, "{a:?}");
    assert_eq!((b, c), (None, None));
    assert!((d.unwrap() - 0.2807).abs() < 1e-12, "{d:?}");
    assert!(
        emu.commands()
            .ends_with(&[Decoded::GetPosition { channel: 8 }, Decoded::GetPosition { channel: 11 }])
    );
}

#[test]
fn open_rig_uses_the_rig_files_protocol() {
    let rig =
        RigFile::from_toml_str("[serial]\nprotocol = \"pololu\"\ndevice_number = 12\n", "rig.toml").unwrap();
    let emu = Emulator::start();
    let mut m = Maestro::open_rig(emu.path_str(), &rig).unwrap();
    assert_eq!(m.protocol(), Protocol::Pololu { device: 12 });
    m.get_errors().unwrap();
    assert_eq!(raw_bytes(&emu), [vec![0xAA, 0x0C, 0x21]]);
}

/// What the emulator must decode for a command `rbrps` encodes.
fn expected(c: &Command) -> Decoded {
    match c {
        Command::SetTarget { channel, target } => {
            Decoded::SetTarget { channel: *channel, target: target.quarter_micros() }
        }
        Command::SetMultipleTargets { first_channel, targets } => Decoded::SetMultipleTargets {
            first_channel: *first_channel,
            targets: targets.iter().map(|t| t.quarter_micros()).collect(),
        },
        Command::SetSpeed { channel, speed } => Decoded::SetSpeed { channel: *channel, speed: *speed },
        Command::SetAcceleration { channel, acceleration } => {
            Decoded::SetAcceleration { channel: *channel, acceleration: *acceleration }
        }
        Command::GetPosition { channel } => Decoded::GetPosition { channel: *channel },
        Command::GetMovingState => Decoded::GetMovingState,
        Command::GetErrors => Decoded::GetErrors,
        Command::GoHome => Decoded::GoHome,
    }
}

fn command() -> impl Strategy<Value = Command> {
    let pulse = (0u16..=0x3FFF).prop_map(q);
    prop_oneof![
        (0u8..24, pulse.clone()).prop_map(|(channel, target)| Command::SetTarget { channel, target }),
        (0u8..20, prop::collection::vec(pulse, 1..=4))
            .prop_map(|(first_channel, targets)| Command::SetMultipleTargets { first_channel, targets }),
        (0u8..24, 0u16..=0x3FFF).prop_map(|(channel, speed)| Command::SetSpeed { channel, speed }),
        (0u8..24, 0u16..=255)
            .prop_map(|(channel, acceleration)| Command::SetAcceleration { channel, acceleration }),
        (0u8..24).prop_map(|channel| Command::GetPosition { channel }),
        Just(Command::GetMovingState),
        Just(Command::GetErrors),
        Just(Command::GoHome),
    ]
}

proptest! {
    /// A stream of encoded commands parses back, byte by byte, into the same commands in both framings.
    #[test]
    fn every_encoded_command_parses_back(commands in prop::collection::vec(command(), 1..20), device in 0u8..=127) {
        for (protocol, framing) in [(Protocol::Compact, Framing::Compact), (Protocol::Pololu { device }, Framing::Pololu { device })] {
            let mut parser = Parser::default();
            let mut parsed = Vec::new();
            for c in &commands {
                for byte in c.encode(protocol).unwrap() {
                    parsed.extend(parser.push(byte));
                }
            }
            prop_assert!(parsed.iter().all(|p| p.framing == framing));
            let decoded: Vec<Decoded> = parsed.into_iter().map(|p| p.decoded).collect();
            let wanted: Vec<Decoded> = commands.iter().map(expected).collect();
            prop_assert_eq!(decoded, wanted);
        }
    }
}

#[test]
fn the_brake_decoder_flags_a_brake_change_during_a_ramp() {
    // What the controller tests will check: a brake output that changes while an actuator's pulse ramps.
    let emu = Emulator::start();
    emu.set_position(0, 6000);
    let rig = RigFile::default();
    let mut m = open(&emu);
    m.set_brakes(&rig, [BrakeState::Locked; 4]).unwrap();
    m.set_speed(0, 1).unwrap(); // 20 s for the move below: still ramping at the brake change
    m.set_target(0, q(8000)).unwrap();
    m.set_brakes(&rig, [BrakeState::Released, BrakeState::Locked, BrakeState::Locked, BrakeState::Locked])
        .unwrap();
    m.get_errors().unwrap(); // a round trip: everything before it has reached the card
    let samples = brake_outputs_over_time(&emu.log(), &rig.brake_channels());
    assert_eq!(samples.len(), 2, "{samples:?}");
    assert!(samples[0].ramping.is_empty(), "{samples:?}");
    assert_eq!(samples[1].high, [true, false, false, false]);
    assert_eq!(samples[1].ramping, [0], "channel 0 was ramping when brake 1 was released");
}

#[test]
fn the_monitor_flags_an_actuator_sent_away_while_every_brake_is_locked() {
    // The driver used as the controller would, then as the fault stop did: a "hold" of leg 1 at
    // another leg's pulse with every brake locked. Only that last packet breaks rules 4 and 5.
    let emu = Emulator::start();
    for c in 0..4 {
        emu.set_position(c, 6000);
    }
    let rig = RigFile::default();
    let mut m = open(&emu);
    m.startup(&rig).unwrap();
    let plan = pulse_polyline(&[[0.3307; 4], [0.3307, 0.3407, 0.3307, 0.3307]]);
    let mut monitor =
        Monitor::new([4, 5, 6, 7], [0, 1, 2, 3], Duration::from_millis(50), Duration::from_millis(100));
    monitor.plan = Some(plan);
    let locked = BrakeState::Locked;
    let released = BrakeState::Released;
    m.set_brakes(&rig, [locked, released, locked, released]).unwrap();
    std::thread::sleep(Duration::from_millis(60));
    m.set_actuator_pulses(&rig, [q(6000), q(6200), q(6000), q(6000)]).unwrap(); // half-way along the plan
    eventually("the ramp ends", || m.get_position(1).unwrap() == q(6200));
    std::thread::sleep(Duration::from_millis(120));
    m.set_brakes(&rig, [locked; 4]).unwrap();
    m.get_errors().unwrap();
    assert!(monitor.check(&emu.log()).is_empty(), "{:?}", monitor.check(&emu.log()));
    m.set_actuator_pulses(&rig, [q(6200), q(6200), q(6000), q(6000)]).unwrap();
    m.get_errors().unwrap();
    let rules: Vec<u8> = monitor.check(&emu.log()).iter().map(|v| v.rule).collect();
    assert_eq!(rules, [4, 5], "{:?}", monitor.check(&emu.log()));
}
