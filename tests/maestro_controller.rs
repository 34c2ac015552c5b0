//! `rbrps controller --port` against the Maestro emulator on a real pseudo-terminal, with a real executor
//! process over iceoryx2: the safety rules are checked in the byte stream the card received, and the card
//! is unplugged, silenced or made to report errors mid-run.

mod common;

use common::maestro_emulator::{
    BrakeSample, CHANNELS, Emulator, PROTOCOL_ERROR, Record, brake_outputs_over_time,
};
use common::procs::{Proc, Universe, Watcher};
use rbrps::controller::fault;
use rbrps::ipc::State;
use std::time::{Duration, Instant};

const BRAKES: [u8; 4] = [4, 5, 6, 7];
const ACTUATORS: [usize; 4] = [0, 1, 2, 3];
/// The rig file of these tests: the default wiring, timings that differ from the defaults. The reply time-out
/// is 200 ms, not 100: the emulator thread shares two loaded CPUs with the whole test suite.
const RIG: &str = "[serial]\nreply_timeout_ms = 200\n[brakes]\nengage_time_ms = 60\nrelease_time_ms = 40\n\
                   [motion]\nsettle_margin_ms = 150\n";
const REPLY_TIMEOUT: Duration = Duration::from_millis(200);
const ENGAGE: Duration = Duration::from_millis(60);
const SETTLE_MARGIN: Duration = Duration::from_millis(150);
/// 1500 µs: mid-stroke, the built-in robot's home length.
const HOME_PULSE: u16 = 6000;

struct Rig {
    emu: Emulator,
    u: Universe,
    dir: tempfile::TempDir,
}

impl Rig {
    /// An emulated card driving the actuators at home, every brake low.
    fn new(tag: &str) -> Self {
        let rig = Self::not_driving(tag);
        for ch in ACTUATORS {
            rig.emu.set_position(ch as u8, HOME_PULSE);
        }
        rig
    }

    /// An emulated card after power-up with the actuator channels off (position 0), every brake low.
    fn not_driving(tag: &str) -> Self {
        let emu = Emulator::start();
        for ch in BRAKES {
            emu.set_position(ch, 4000);
        }
        Self { emu, u: Universe::new(tag), dir: tempfile::tempdir().unwrap() }
    }

    fn controller(&self) -> Proc {
        let rig = self.dir.path().join("rig.toml");
        std::fs::write(&rig, RIG).unwrap();
        let rig = rig.display().to_string();
        self.u.spawn(&["controller", "--port", self.emu.path_str(), "--rig", &rig, "--json"])
    }

    fn executor(&self, repeat: usize) -> Proc {
        self.u.spawn(&["demo-executor", "--json", "--repeat", &repeat.to_string(), "--heartbeat-ms", "500"])
    }

    /// Starts the controller, runs the demonstration trajectory once to its end; returns the controller.
    fn run_demo(&self) -> Proc {
        let controller = self.controller();
        self.u.watcher().wait_alive();
        let (status, out, err) = self.executor(1).wait(Duration::from_secs(60));
        assert!(status.success(), "executor failed: {out} {err}");
        controller
    }

    /// SIGTERM to the controller, which must exit 0; then nothing may be left of the universe.
    fn stop(self, controller: Proc) {
        controller.sigterm();
        let (status, _, err) = controller.wait(Duration::from_secs(5));
        assert!(status.success(), "{err}");
        self.u.finish();
    }

    /// Waits until some brake output is high (a pair was released).
    fn wait_released(&self) {
        let start = Instant::now();
        while !BRAKES.iter().any(|&c| self.emu.target(c) >= 6000) {
            assert!(start.elapsed() < Duration::from_secs(10), "no brake was ever released");
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

fn high(s: &BrakeSample) -> Vec<usize> {
    (0..4).filter(|&k| s.high[k]).collect()
}

/// When each actuator target last changed before `at`.
fn last_actuator_change(log: &[Record], at: Duration) -> Option<Duration> {
    let mut prev: Option<[u16; CHANNELS]> = None;
    let mut last = None;
    for r in log.iter().filter(|r| r.applied && r.at < at) {
        if prev.is_some_and(|p| ACTUATORS.iter().any(|&c| p[c] != r.targets[c])) {
            last = Some(r.at);
        }
        prev = Some(r.targets);
    }
    last
}

/// The safety rules of SPEC §6, checked on what the card received.
fn check_byte_stream(log: &[Record]) -> Vec<BrakeSample> {
    let samples = brake_outputs_over_time(log, &BRAKES);
    for pair in samples.windows(2) {
        let (before, after) = (high(&pair[0]), high(&pair[1]));
        assert!(after.len() <= 2, "more than two brake outputs high: {:?}", pair[1]);
        let locks_only = after.iter().all(|k| before.contains(k));
        let releases_only = before.iter().all(|k| after.contains(k));
        assert!(locks_only || releases_only, "a brake locked and another released at once: {pair:?}");
        if !locks_only {
            // A release follows the locking of the new pair after the engage time.
            let gap = pair[1].at - pair[0].at;
            assert!(
                gap >= ENGAGE,
                "released {gap:?} after the previous brake change (engage time {ENGAGE:?})"
            );
        }
        assert!(
            pair[1].ramping.iter().all(|c| !ACTUATORS.contains(&usize::from(*c))),
            "brake change while ramping: {pair:?}"
        );
        if let Some(moved) = last_actuator_change(log, pair[1].at) {
            let still = pair[1].at - moved;
            assert!(still >= SETTLE_MARGIN, "brakes changed {still:?} after an actuator target changed");
        }
    }
    samples
}

#[test]
fn a_trajectory_on_the_card_keeps_every_safety_rule_in_the_byte_stream() {
    let rig = Rig::new("mae2e");
    let controller = rig.run_demo();
    let samples = check_byte_stream(&rig.emu.log());
    let released: Vec<Vec<usize>> = samples.iter().map(high).filter(|h| !h.is_empty()).collect();
    assert!(released.contains(&vec![2, 3]) && released.contains(&vec![0, 1]), "pairs released: {released:?}");
    assert!(samples.last().is_some_and(|s| high(s).is_empty()), "brakes not all locked at the end");
    // The demo goes out and back: the actuators end at home; they did move on the way.
    for ch in ACTUATORS {
        assert!(
            rig.emu.target(ch as u8).abs_diff(HOME_PULSE) <= 1,
            "channel {ch} ends at {}",
            rig.emu.target(ch as u8)
        );
    }
    let moved =
        rig.emu.log().iter().any(|r| ACTUATORS.iter().any(|&c| r.targets[c].abs_diff(HOME_PULSE) > 40));
    assert!(moved, "the actuators never moved");
    rig.stop(controller);
}

/// The controller, a watcher and a long trajectory running, once a pair is released.
fn mid_run(rig: &Rig) -> (Proc, Watcher, Proc) {
    let controller = rig.controller();
    let watcher = rig.u.watcher();
    watcher.wait_alive();
    let executor = rig.executor(50);
    rig.wait_released();
    (controller, watcher, executor)
}

/// Does `fault` to the card mid-run; returns the controller's exit, its standard error and the states seen
/// until FAULT.
fn fault_mid_run(rig: &Rig, fault: impl FnOnce(&Emulator)) -> (std::process::ExitStatus, String, Vec<State>) {
    let (controller, watcher, _executor) = mid_run(rig);
    fault(&rig.emu);
    let states = watcher.watch(Duration::from_secs(5), |s, _| s.mode == 4);
    let (status, _, err) = controller.wait(Duration::from_secs(5));
    (status, err, states)
}

#[test]
fn an_unplugged_card_is_a_published_fault_and_a_clean_non_zero_exit() {
    let rig = Rig::new("maeunplug");
    let (status, err, states) = fault_mid_run(&rig, |emu| emu.close());
    let last = states.last().unwrap();
    assert!(last.faults & fault::RIG_LOST != 0, "faults {:#x}", last.faults);
    assert_eq!(last.released_count(), 0, "{last:?}");
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("lost the rig") && !err.contains("panicked"), "{err}");
    drop(states);
    rig.u.finish();
}

#[test]
fn a_silent_card_faults_and_the_last_bytes_lock_every_brake() {
    let rig = Rig::new("maesilent");
    let silent_from = std::cell::Cell::new(Duration::ZERO);
    let (status, err, states) = fault_mid_run(&rig, |emu| {
        silent_from.set(emu.log().last().unwrap().at);
        emu.set_silent(true);
    });
    assert!(states.last().unwrap().faults & fault::RIG_LOST != 0);
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("did not take or answer"), "{err}");
    // The card still listens: what the controller sent after the silence began ends with every brake low,
    // within two reply time-outs and a few cycles.
    let samples = check_byte_stream(&rig.emu.log());
    let last = samples.last().unwrap();
    assert!(high(last).is_empty(), "{samples:?}");
    assert!(
        last.at >= silent_from.get()
            && last.at - silent_from.get() < 2 * REPLY_TIMEOUT + Duration::from_millis(100),
        "{last:?}"
    );
    rig.u.finish();
}

#[test]
fn card_errors_lock_every_brake_and_keep_the_controller_up() {
    let rig = Rig::new("maeerrors");
    let (status, err, states) = {
        let (controller, watcher, _executor) = mid_run(&rig);
        rig.emu.set_errors(PROTOCOL_ERROR);
        let states = watcher.watch(Duration::from_secs(5), |s, _| s.mode == 4 && s.all_locked());
        // Still alive: the heartbeat goes on in FAULT.
        let beat = states.last().unwrap().heartbeat;
        let later = watcher.watch(Duration::from_secs(2), |s, _| s.heartbeat > beat + 20);
        assert_eq!(later.last().unwrap().mode, 4);
        controller.sigterm();
        let (status, _, err) = controller.wait(Duration::from_secs(5));
        (status, err, states)
    };
    let last = states.last().unwrap();
    assert!(last.faults & fault::CARD_ERROR != 0, "faults {:#x}", last.faults);
    assert_eq!(last.card_errors & PROTOCOL_ERROR, PROTOCOL_ERROR);
    assert!(status.success(), "{err}");
    assert!(high(check_byte_stream(&rig.emu.log()).last().unwrap()).is_empty());
    rig.u.finish();
}

#[test]
fn the_card_pulses_are_published_in_the_state() {
    let rig = Rig::new("maepulses");
    let controller = rig.controller();
    let watcher = rig.u.watcher();
    let states = watcher.watch(Duration::from_secs(10), |s, _| s.card_pulses.iter().all(|&p| p != 0));
    assert!(states.last().unwrap().card_pulses.iter().all(|&p| p.abs_diff(HOME_PULSE) <= 1));
    drop(watcher);
    rig.stop(controller);
}

#[test]
fn actuators_the_card_was_not_driving_wait_a_full_stroke_before_any_brake_change() {
    let rig = Rig::not_driving("maeoff");
    let controller = rig.run_demo();
    let log = rig.emu.log();
    let first_target =
        log.iter().find(|r| ACTUATORS.iter().any(|&c| r.targets[c] != 0)).expect("a target").at;
    let samples = check_byte_stream(&log);
    let first_release = samples.iter().find(|s| !high(s).is_empty()).expect("a release").at;
    // 0.1 m of stroke at 0.02 m/s, plus the settle margin: nobody knows where the actuators were.
    let full_stroke = Duration::from_secs(5) + SETTLE_MARGIN;
    assert!(
        first_release - first_target >= full_stroke,
        "released {:?} after the first target",
        first_release - first_target
    );
    rig.stop(controller);
}

#[test]
fn a_missing_or_busy_port_is_bad_input() {
    let u = Universe::new("maeports");
    let (status, _, err) =
        u.spawn(&["controller", "--port", "/dev/rbrps-no-such-card"]).wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("/dev/rbrps-no-such-card") && err.contains("does not exist"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    let emu = Emulator::start();
    let _held = serialport::new(emu.path_str(), 115_200).open().expect("the test holds the port");
    let (status, _, err) = u.spawn(&["controller", "--port", emu.path_str()]).wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("busy"), "{err}");

    let emu = Emulator::start();
    emu.set_silent(true);
    let (status, _, err) = u.spawn(&["controller", "--port", emu.path_str()]).wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("command port"), "{err}");
    u.finish();
}

/// When the brake outputs were last all low, if they are now.
fn all_low_since(rig: &Rig) -> Option<Duration> {
    let samples = brake_outputs_over_time(&rig.emu.log(), &BRAKES);
    samples.last().filter(|s| high(s).is_empty()).map(|s| s.at)
}

#[test]
fn sigterm_mid_run_locks_every_brake_on_the_card_and_exits_0() {
    let rig = Rig::new("maeterm");
    let (controller, watcher, executor) = mid_run(&rig);
    let at = rig.emu.log().last().unwrap().at;
    controller.sigterm();
    let (status, _, err) = controller.wait(Duration::from_secs(5));
    assert!(status.success(), "{err}");
    let locked = all_low_since(&rig).expect("every brake output low at the end");
    assert!(
        locked >= at && locked - at < Duration::from_millis(100),
        "locked {:?} after SIGTERM",
        locked - at
    );
    check_byte_stream(&rig.emu.log());
    // The executor sees the controller go and stops with an error.
    assert!(!executor.wait(Duration::from_secs(5)).0.success());
    drop(watcher);
    rig.u.finish();
}

#[test]
fn a_killed_executor_trips_the_watchdog_and_the_card_locks_every_brake() {
    let rig = Rig::new("maekill");
    let (controller, watcher, executor) = mid_run(&rig);
    let at = rig.emu.log().last().unwrap().at;
    executor.kill_9();
    drop(executor);
    let states = watcher.watch(Duration::from_secs(5), |s, _| s.mode == 4);
    assert!(states.last().unwrap().faults & fault::WATCHDOG != 0);
    std::thread::sleep(Duration::from_millis(50));
    let locked = all_low_since(&rig).expect("every brake output low after the watchdog");
    // The watchdog (100 ms) plus a cycle or two and their queries (the exact watchdog time is tested on the
    // simulated rig, tests/multiprocess.rs).
    assert!(locked - at < Duration::from_millis(250), "locked {:?} after the kill", locked - at);
    check_byte_stream(&rig.emu.log());
    drop(watcher);
    rig.stop(controller);
}

#[test]
fn a_leg_with_declared_feedback_reports_its_potentiometer_as_the_measured_length() {
    let rig = Rig::new("maefeedback");
    // Leg 1's potentiometer on analog channel 8: raw 100 at the stroke minimum, 900 at the maximum; it reads
    // 300, a quarter of the stroke, although the card's pulse says mid-stroke.
    let file = rig.dir.path().join("feedback.toml");
    let text = format!(
        "{RIG}[[legs]]\nfeedback = {{ channel = 8, raw_at_min = 100, raw_at_max = 900 }}\n[[legs]]\n[[legs]]\n[[legs]]\n"
    );
    std::fs::write(&file, text).unwrap();
    rig.emu.set_input(8, 300);
    let controller =
        rig.u.spawn(&["controller", "--port", rig.emu.path_str(), "--rig", file.to_str().unwrap()]);
    let watcher = rig.u.watcher();
    let states = watcher.watch(Duration::from_secs(10), |s, _| s.heartbeat > 20);
    let s = states.last().unwrap();
    let quarter = 0.2807 + 0.25 * 0.1;
    assert!(
        (s.lengths[0] - quarter).abs() < 1e-9,
        "leg 1 measured {} m, feedback says {quarter} m",
        s.lengths[0]
    );
    assert!((s.lengths[1] - 0.3307).abs() < 1e-9, "leg 2 (no feedback) is the estimate at its held pulse");
    drop(watcher);
    rig.stop(controller);
}
