//! `rbrps controller --port` against the Maestro emulator on a real pseudo-terminal, with a real executor
//! process over iceoryx2: the safety rules are checked in the byte stream the card received
//! (`common::maestro_monitor`), and the card is unplugged, silenced or made to report errors mid-run. The
//! line faults of issue 15 (hiccups, lost, doubled, misdirected and stray bytes) are in
//! tests/maestro_faults.rs.

mod common;

use common::maestro_emulator::{BrakeSample, Emulator, LineFault, PROTOCOL_ERROR, brake_outputs_over_time};
use common::maestro_rig::{ACTUATORS, BRAKES, HOME_PULSE, RigRun, demo_polyline, idle_and_clean, send};
use common::procs::{Proc, Universe, Watcher};
use rbrps::controller::fault;
use rbrps::ipc::State;
use rbrps::ipc::payload::CommandKind;
use std::time::Duration;

/// The rig file of these tests: the default wiring, timings that differ from the defaults. The reply time-out
/// is 300 ms, not 100: the emulator thread shares two loaded CPUs with the whole test suite, and a hiccup
/// of 120-150 ms must stay clearly inside it.
const RIG: &str = "[serial]\nreply_timeout_ms = 300\n[brakes]\nengage_time_ms = 60\nrelease_time_ms = 40\n\
                   [motion]\nsettle_margin_ms = 150\n";
const REPLY_TIMEOUT: Duration = Duration::from_millis(300);
const ENGAGE: Duration = Duration::from_millis(60);
const SETTLE_MARGIN: Duration = Duration::from_millis(150);
/// The demo executor's repeats in the runs that are interrupted mid-way.
const LONG: usize = 50;

type Rig = RigRun;

/// What these tests add to the shared harness.
trait DemoRig {
    fn make(tag: &str) -> Self;
    fn run_demo(&self) -> Proc;
    fn check_byte_stream(&self, repeat: usize, stop_at: Option<Duration>) -> Vec<BrakeSample>;
}

impl DemoRig for RigRun {
    /// An emulated card driving the actuators at home, every brake low, with this file's rig file.
    fn make(tag: &str) -> Self {
        RigRun::new(tag, RIG)
    }

    /// Starts the controller, runs the demonstration trajectory once to its end; returns the controller.
    fn run_demo(&self) -> Proc {
        let controller = self.controller();
        self.u.watcher().wait_alive();
        let (status, out, err) = self.demo_executor(1).wait(Duration::from_secs(60));
        assert!(status.success(), "executor failed: {out} {err}");
        controller
    }

    /// The wire rules on everything the card received, with the demo trajectory `repeat` times as the plan
    /// and a stop (fault or shutdown) from `stop_at` on; the brake outputs over time.
    fn check_byte_stream(&self, repeat: usize, stop_at: Option<Duration>) -> Vec<BrakeSample> {
        let log = self.emu.log();
        let mut monitor = self.monitor(ENGAGE, SETTLE_MARGIN);
        monitor.plan = Some(demo_polyline(repeat));
        monitor.stop_at = stop_at;
        monitor.assert_clean(&log);
        brake_outputs_over_time(&log, &BRAKES)
    }
}

fn high(s: &BrakeSample) -> Vec<usize> {
    (0..4).filter(|&k| s.high[k]).collect()
}

#[test]
fn a_trajectory_on_the_card_keeps_every_safety_rule_in_the_byte_stream() {
    let rig = Rig::make("mae2e");
    let controller = rig.run_demo();
    let samples = rig.check_byte_stream(1, None);
    let released: Vec<Vec<usize>> = samples.iter().map(high).filter(|h| !h.is_empty()).collect();
    assert!(released.contains(&vec![2, 3]) && released.contains(&vec![0, 1]), "pairs released: {released:?}");
    assert!(samples.last().is_some_and(|s| high(s).is_empty()), "brakes not all locked at the end");
    // The demo goes out and back: the actuators end at home; they did move on the way.
    for ch in ACTUATORS {
        assert!(rig.emu.target(ch).abs_diff(HOME_PULSE) <= 1, "channel {ch} ends at {}", rig.emu.target(ch));
    }
    let moved = rig
        .emu
        .log()
        .iter()
        .any(|r| ACTUATORS.iter().any(|&c| r.targets[usize::from(c)].abs_diff(HOME_PULSE) > 40));
    assert!(moved, "the actuators never moved");
    rig.stop(controller);
}

/// The controller, a watcher and a long trajectory running, once a pair is released.
fn mid_run(rig: &Rig) -> (Proc, Watcher, Proc) {
    let controller = rig.controller();
    let watcher = rig.u.watcher();
    watcher.wait_alive();
    let executor = rig.demo_executor(LONG);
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
    let rig = Rig::make("maeunplug");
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
fn a_silent_card_faults_locks_every_brake_and_reset_works_once_it_answers_again() {
    let rig = Rig::make("maesilent");
    let (controller, watcher, _executor) = mid_run(&rig);
    let silent_from = rig.emu.now();
    rig.emu.set_silent(true);
    let states = watcher.watch(Duration::from_secs(5), |s, _| s.mode == 4);
    let fault_state = *states.last().unwrap();
    assert!(fault_state.faults & fault::LINK != 0, "faults {:#x}", fault_state.faults);
    // The heartbeat goes on; a Reset does not leave FAULT while nothing the card says is trusted.
    send(&rig.u, CommandKind::Reset, 1_000_000);
    let beat = fault_state.heartbeat;
    let later = watcher.watch(Duration::from_secs(2), |s, _| s.heartbeat > beat + 60);
    assert!(
        later.iter().all(|s| s.mode == 4 && s.released_count() == 0),
        "left FAULT while the card was silent"
    );
    // The card still listens: the brakes went low within one reply time-out and a few cycles.
    let samples = rig.check_byte_stream(LONG, Some(silent_from));
    let low = samples.iter().find(|s| s.at >= silent_from && high(s).is_empty()).expect("every brake low");
    assert!(
        low.at - silent_from < REPLY_TIMEOUT + Duration::from_millis(100),
        "locked {:?} late",
        low.at - silent_from
    );
    // It answers again: the link resynchronises (readings come back), then a Reset leaves FAULT for good.
    rig.emu.set_silent(false);
    watcher.watch(Duration::from_secs(5), |s, _| s.lengths.iter().all(|l| l.is_finite()));
    send(&rig.u, CommandKind::Reset, 1_000_001);
    let idle = watcher.watch(Duration::from_secs(2), |s, _| idle_and_clean(s));
    let beat = idle.last().unwrap().heartbeat;
    let after = watcher.watch(Duration::from_secs(2), |s, _| s.heartbeat > beat + 40);
    assert!(after.iter().all(idle_and_clean), "IDLE did not last: {:?}", after.last());
    drop(watcher);
    rig.stop(controller);
}

#[test]
fn a_hiccup_shorter_than_the_reply_timeout_is_no_fault() {
    // The card stops reading for 120 ms (the reply time-out is 300): the loop waits for the late reply (the
    // commands that came meanwhile feed the watchdog in the next cycle); the card applies its queued targets
    // late, and the settling and brake timings follow it (a write counts from the card's answer).
    let rig = Rig::make("maeshort");
    let controller = rig.controller();
    let watcher = rig.u.watcher();
    watcher.wait_alive();
    let executor = rig.demo_executor(2);
    rig.wait_released();
    for _ in 0..3 {
        std::thread::sleep(Duration::from_millis(300));
        rig.emu.inject(LineFault::Hiccup(Duration::from_millis(120)));
    }
    let (status, out, err) = executor.wait(Duration::from_secs(30));
    assert!(status.success(), "a hiccup within the reply time-out failed the run: {out} {err}");
    rig.check_byte_stream(2, None);
    drop(watcher);
    rig.stop(controller);
}

#[test]
fn a_card_that_stalls_as_a_brake_locks_still_gets_the_engage_time_before_any_release() {
    // The card stops for 150 ms (within the 300-ms reply time-out) just as the lock of a pair switch
    // arrives, and applies it late. The engage time counts from when the card had the lock — the answer to
    // a query sent after it — not from when it was written: the release must come at least the engage time
    // after the lock on the card's own clock (rule 2 of the monitor).
    let rig = Rig::make("maestall");
    let controller = rig.controller();
    let watcher = rig.u.watcher();
    watcher.wait_alive();
    let executor = rig.demo_executor(1);
    // Running on pair 1,2 (brakes of legs 3,4 released); the switch to 3,4 locks them first.
    watcher.watch(Duration::from_secs(10), |s, _| s.mode == 1 && s.pair == [1, 2]);
    rig.emu.inject(LineFault::HiccupBefore { channel: BRAKES[2], stall: Duration::from_millis(150) });
    let (status, out, err) = executor.wait(Duration::from_secs(30));
    assert!(status.success(), "{out} {err}");
    assert!(!rig.emu.fault_pending(), "the stall never came");
    rig.check_byte_stream(1, None);
    drop(watcher);
    rig.stop(controller);
}

#[test]
fn card_errors_lock_every_brake_and_keep_the_controller_up() {
    let rig = Rig::make("maeerrors");
    let stop_at;
    let (status, err, states) = {
        let (controller, watcher, _executor) = mid_run(&rig);
        stop_at = rig.emu.now();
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
    assert!(high(rig.check_byte_stream(LONG, Some(stop_at)).last().unwrap()).is_empty());
    rig.u.finish();
}

#[test]
fn the_card_pulses_are_published_in_the_state() {
    let rig = Rig::make("maepulses");
    let controller = rig.controller();
    let watcher = rig.u.watcher();
    let states = watcher.watch(Duration::from_secs(10), |s, _| s.card_pulses.iter().all(|&p| p != 0));
    assert!(states.last().unwrap().card_pulses.iter().all(|&p| p.abs_diff(HOME_PULSE) <= 1));
    drop(watcher);
    rig.stop(controller);
}

#[test]
fn actuators_the_card_was_not_driving_wait_a_full_stroke_before_any_brake_change() {
    let rig = RigRun::not_driving("maeoff", RIG);
    let controller = rig.run_demo();
    let log = rig.emu.log();
    let first_target =
        log.iter().find(|r| ACTUATORS.iter().any(|&c| r.targets[usize::from(c)] != 0)).expect("a target").at;
    let samples = rig.check_byte_stream(1, None);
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
    let rig = Rig::make("maeterm");
    let (controller, watcher, executor) = mid_run(&rig);
    let at = rig.emu.now();
    controller.sigterm();
    let (status, _, err) = controller.wait(Duration::from_secs(5));
    assert!(status.success(), "{err}");
    let locked = all_low_since(&rig).expect("every brake output low at the end");
    assert!(
        locked >= at && locked - at < Duration::from_millis(100),
        "locked {:?} after SIGTERM",
        locked - at
    );
    rig.check_byte_stream(LONG, Some(at));
    // The executor sees the controller go and stops with an error.
    assert!(!executor.wait(Duration::from_secs(5)).0.success());
    drop(watcher);
    rig.u.finish();
}

#[test]
fn a_killed_executor_trips_the_watchdog_and_the_card_locks_every_brake() {
    let rig = Rig::make("maekill");
    let (controller, watcher, executor) = mid_run(&rig);
    let at = rig.emu.now();
    executor.kill_9();
    drop(executor);
    let states = watcher.watch(Duration::from_secs(5), |s, _| s.mode == 4);
    assert!(states.last().unwrap().faults & fault::WATCHDOG != 0);
    std::thread::sleep(Duration::from_millis(50));
    let locked = all_low_since(&rig).expect("every brake output low after the watchdog");
    // The watchdog (100 ms) plus a cycle or two and their queries (the exact watchdog time is tested on the
    // simulated rig, tests/multiprocess.rs).
    assert!(locked - at < Duration::from_millis(250), "locked {:?} after the kill", locked - at);
    rig.check_byte_stream(LONG, Some(at));
    drop(watcher);
    rig.stop(controller);
}

#[test]
fn rig_stop_mid_drive_locks_the_card_through_the_safe_sequence_and_ends_the_run() {
    let rig = Rig::make("maestop");
    let (controller, watcher, executor) = mid_run(&rig);
    // Mid-drive: RUNNING with the targets moving.
    let mut last: Option<State> = None;
    watcher.watch(Duration::from_secs(20), |s, _| {
        let moving = last.is_some_and(|l| l.targets != s.targets);
        last = Some(*s);
        s.mode == 1 && moving
    });
    let (status, out, err) = rig.u.spawn(&["rig", "stop", "--json"]).wait(Duration::from_secs(10));
    assert!(status.success(), "rig stop: {out} {err}");
    let stopped: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(stopped["stopped_owner"]["pid"].as_u64(), Some(u64::from(executor.0.id())), "{stopped}");
    let (status, out, _) = executor.wait(Duration::from_secs(5));
    assert_eq!(status.code(), Some(1), "{out}");
    assert!(out.contains("stopped by"), "{out}");
    let states = watcher.watch(Duration::from_secs(5), |s, _| s.mode == 0 && s.all_locked());
    assert_eq!(states.last().unwrap().faults, 0, "{:?}", states.last());
    assert!(BRAKES.iter().all(|&c| rig.emu.target(c) < 6000), "a brake output is still high");
    // A Stop is no fault: the card got every brake locked through the safe sequence (at rest, after the
    // settle margin), never a target off the demo's path — the wire rules with no stop exemption.
    rig.check_byte_stream(LONG, None);
    drop(watcher);
    rig.stop(controller);
}

fn pose_of(s: &State) -> rbrps::kinematics::Pose {
    rbrps::kinematics::Pose::from_array(s.pose)
}

/// Issue 19 on the card: started with `--pose home` the controller tracks the pose through a plan; after a
/// Stop mid-drive `plan --from-rig` plans from it and `execute` reaches the goal, the card's bytes keeping
/// the wire rules throughout.
#[test]
fn a_card_started_with_a_pose_reports_it_and_plan_from_the_rig_goes_on_after_a_stop() {
    let rig = Rig::make("maepose");
    let controller = rig.controller_with(&["--pose", "home"]);
    let watcher = rig.u.watcher();
    let idle = watcher.wait_alive();
    let model = rbrps::model::RobotModel::builtin();
    assert!(pose_of(&idle).distance(&model.home, 0.1) < 1e-12, "{idle:?}");

    let plan_path = common::maestro_rig::default_plan();
    let plan = rbrps::plan::Plan::from_json(&std::fs::read_to_string(plan_path).unwrap()).unwrap();
    let executor = rig.execute(plan_path);
    let start = plan.start.lengths;
    // Well past the first maneuver's via pose, mid-drive.
    let mut switches = 0;
    let mut last_pair = idle.pair;
    watcher.watch(Duration::from_secs(30), |s, _| {
        switches += usize::from(s.pair != last_pair && s.pair != [0, 0]);
        last_pair = s.pair;
        s.mode == 1 && switches >= 2 && (0..4).any(|k| (s.lengths[k] - start[k]).abs() > 5e-3)
    });
    let (status, out, err) = rig.u.spawn(&["rig", "stop"]).wait(Duration::from_secs(10));
    assert!(status.success(), "rig stop: {out} {err}");
    assert_eq!(executor.wait(Duration::from_secs(5)).0.code(), Some(1));
    let stopped =
        *watcher.watch(Duration::from_secs(5), |s, _| s.mode == 0 && s.all_locked()).last().unwrap();
    // The tracked pose is one the measured lengths close at, and far from home.
    let pose = pose_of(&stopped);
    assert!(pose.is_finite(), "the Stop lost the pose: {stopped:?}");
    let at = rbrps::kinematics::leg_states(&model, &pose).map(|l| l.length);
    assert!((0..4).all(|k| (at[k] - stopped.lengths[k]).abs() < 1e-9), "{at:?} vs {:?}", stopped.lengths);
    assert!(pose.distance(&model.home, 0.1) > 1e-3, "the Stop came too early: {stopped:?}");

    // The plan's start was home, the rig is not there: the old plan is refused, a plan from the rig runs.
    let (status, _, err) = rig.execute(plan_path).wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(1), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let next = dir.path().join("from-rig.json");
    let goal = plan.goal.pose.to_array().map(|v| v.to_string()).join(",");
    let (status, out, err) = rig
        .u
        // A small roadmap: the direct maneuver is always a candidate, and the test is about the start.
        .spawn(&[
            "plan",
            "--from-rig",
            "--to",
            &goal,
            "--samples",
            "60",
            "--out",
            next.to_str().unwrap(),
            "--json",
        ])
        .wait(Duration::from_secs(60));
    assert!(status.success(), "plan --from-rig: {out} {err}");
    let planned: serde_json::Value = serde_json::from_str(&out).unwrap();
    let from: Vec<f64> =
        planned["plan"]["start"]["pose"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!((0..6).all(|k| (from[k] - stopped.pose[k]).abs() < 1e-9), "{from:?} vs {:?}", stopped.pose);
    rig.emu.clear_log();
    let (status, out, err) = rig.execute(&next).wait(Duration::from_secs(60));
    assert!(status.success(), "execute: {out} {err}");
    let done: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (done["completed"].as_bool(), done["pose_source"].as_str()),
        (Some(true), Some("controller")),
        "{done}"
    );
    // The card's lengths are whole quarter-µs pulses: the goal within a fraction of a millimetre.
    assert!(done["pose_error_m"].as_f64().unwrap() < 2e-4, "{done}");
    let mut monitor = rig.monitor(ENGAGE, SETTLE_MARGIN);
    monitor.plan = Some(common::maestro_rig::plan_polyline(&next));
    monitor.assert_clean(&rig.emu.log());
    drop(watcher);
    rig.stop(controller);
}

#[test]
fn a_start_pose_the_cards_lengths_do_not_fit_is_bad_input() {
    let rig = Rig::make("maebadpose");
    let (status, _, err) =
        rig.controller_with(&["--pose", "0.01,0.01,0.31,0,0,0"]).wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("--pose: leg") && err.contains("on the card, the pose needs"), "{err}");
    assert_eq!(err.trim().lines().last().map(|l| l.starts_with("error:")), Some(true), "{err}");
    rig.u.finish();
    // A universe at a time (they take turns): the card after power-up, its actuator channels off.
    let off = RigRun::not_driving("maeoffpose", RIG);
    let (status, _, err) = off.controller_with(&["--pose", "home"]).wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("not known at start-up"), "{err}");
    off.u.finish();
}

#[test]
fn a_leg_with_declared_feedback_reports_its_potentiometer_as_the_measured_length() {
    let rig = Rig::make("maefeedback");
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

/// The demo executor's process is this test binary run again (`common::demo`): its entry point, run
/// only by `common::demo::spawn` (`--ignored`, with the environment that says what to stream).
#[test]
#[ignore = "the demo executor's child process: common::demo::spawn runs it"]
fn demo_executor_child() {
    common::demo::child_main();
}
