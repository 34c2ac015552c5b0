//! Real iceoryx2 between real processes: `rbrps controller --sim` and the demo executor (`common::demo`) as children,
//! this test process as a watcher of the state stream. Every test has its own iceoryx2 prefix and root, so
//! they run in parallel; children are killed in Drop guards, and each test checks that nothing is left in
//! `/dev/shm` or under its root.

mod common;
use common::procs::{Proc, Universe, Watcher};
use std::process::Command;

use std::time::{Duration, Instant};

const WATCHDOG: Duration = Duration::from_millis(100);

/// One isolated iceoryx2 universe with this file's processes.
struct Link {
    u: Universe,
}

impl Link {
    fn new(tag: &str) -> Self {
        Self { u: Universe::new(tag) }
    }

    fn controller(&self) -> Proc {
        self.u.spawn(&["controller", "--sim", "--json"])
    }

    fn executor(&self, repeat: usize) -> Proc {
        common::demo::spawn(&self.u.settings, repeat, 100)
    }

    fn watcher(&self) -> Watcher {
        self.u.watcher()
    }

    fn shm_files(&self) -> Vec<String> {
        self.u.shm_files()
    }

    fn finish(self) {
        self.u.finish()
    }
}

fn json(out: &str) -> serde_json::Value {
    serde_json::from_str(out).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

#[test]
fn a_trajectory_runs_end_to_end_on_the_simulated_rig() {
    let link = Link::new("e2e");
    let controller = link.controller();
    let watcher = link.watcher();
    let home = watcher.wait_alive();
    let executor = link.executor(1);
    let mut pairs = std::collections::BTreeSet::new();
    let mut moved = 0.0f64;
    let states = watcher.watch(Duration::from_secs(30), |s, _| {
        assert!(s.released_count() <= 2, "three brakes released: {s:?}");
        assert_eq!(s.faults, 0, "fault during the run: {s:?}");
        pairs.insert(s.pair);
        moved = moved.max((0..3).map(|k| (s.pose[k] - home.pose[k]).abs()).fold(0.0, f64::max));
        s.mode == 0 && s.last_sequence > 100 && s.all_locked()
    });
    let (status, out, _) = executor.wait(Duration::from_secs(10));
    let report = json(&out);
    assert!(status.success(), "executor failed: {out}");
    assert_eq!(report["final_mode"], "IDLE");
    assert!(report["max_length_error"].as_f64().unwrap() < 2.5e-4, "{report}");
    assert!(pairs.contains(&[1, 2]) && pairs.contains(&[3, 4]), "pairs seen: {pairs:?}");
    assert!(moved > 1e-3, "the platform hardly moved: {moved}");
    // The demo goes out and back: the platform ends at home.
    let last = states.last().unwrap();
    assert!((0..6).all(|k| (last.pose[k] - home.pose[k]).abs() < 1e-6), "{:?} vs {:?}", last.pose, home.pose);
    controller.signal(nix::sys::signal::Signal::SIGTERM);
    let (status, _, _) = controller.wait(Duration::from_secs(5));
    assert!(status.success());
    drop(watcher);
    link.finish();
}

#[test]
fn killing_the_executor_mid_stream_trips_the_watchdog_and_locks_every_brake() {
    let link = Link::new("killexec");
    let _controller = link.controller();
    let watcher = link.watcher();
    watcher.wait_alive();
    let executor = link.executor(50);
    watcher.wait_running();
    // Let it stream for a while, then kill it without warning.
    let (mut last_seq, mut last_command_at) = (0, 0);
    watcher.watch(Duration::from_secs(5), |s, _| {
        if s.last_sequence != last_seq {
            (last_seq, last_command_at) = (s.last_sequence, s.stamp_ns);
        }
        s.last_sequence > 150 && s.released_count() == 2
    });
    executor.signal(nix::sys::signal::Signal::SIGKILL);
    let killed = Instant::now();
    drop(executor);
    let mut locked_at = None;
    let states = watcher.watch(Duration::from_secs(3), |s, now| {
        if s.last_sequence != last_seq {
            (last_seq, last_command_at) = (s.last_sequence, s.stamp_ns);
        }
        if s.mode == 4 && locked_at.is_none() {
            locked_at = Some((now, s.stamp_ns));
        }
        s.mode == 4 && s.all_locked()
    });
    let (locked_wall, fault_stamp) = locked_at.unwrap();
    let fault = states.iter().find(|s| s.mode == 4).unwrap();
    assert_eq!(fault.faults & 1, 1, "not a watchdog fault: {fault:?}");
    assert_eq!(fault.released_count(), 0, "FAULT with brakes released: {fault:?}");
    // Seen from the controller's clock: the fault came one watchdog time after the last command.
    let after = Duration::from_nanos(fault_stamp - last_command_at);
    assert!(after > WATCHDOG - Duration::from_millis(10), "fault only {after:?} after the last command");
    assert!(after <= WATCHDOG + Duration::from_millis(10), "fault {after:?} after the last command");
    // Wall-clock reaction times are the benchmark's (`cargo bench --bench ipc_latency -- --reaction`).
    eprintln!("brakes commanded locked {:?} after the kill", locked_wall - killed);
    // And the brakes report engaged shortly after (engage delay of the simulated brakes: 25 ms).
    let engaged = states.last().unwrap();
    assert!(engaged.all_locked());
    drop(_controller);
    drop(watcher);
    link.finish();
}

/// The executor's heartbeat watch, as a mechanism (how quickly it reacts is measured in
/// `cargo bench --bench ipc_latency -- --reaction`): it follows every beat up to the controller's last one,
/// and calls the controller lost after one heartbeat time-out of silence, not before.
#[test]
fn killing_the_controller_is_noticed_by_the_executor_after_one_heartbeat_time_out() {
    let link = Link::new("killctl");
    let controller = link.controller();
    let watcher = link.watcher();
    watcher.wait_alive();
    let executor = link.executor(50);
    let before = watcher.watch(Duration::from_secs(10), |s, _| s.last_sequence > 100);
    let last_beat = before.last().unwrap().heartbeat;
    controller.signal(nix::sys::signal::Signal::SIGKILL);
    let killed = Instant::now();
    drop(controller);
    let (status, out, _) = executor.wait(Duration::from_secs(5));
    eprintln!("the executor exited {:?} after the kill", killed.elapsed());
    assert_eq!(status.code(), Some(1), "the executor must fail: {out}");
    let report = json(&out);
    let silent_ms = report["silent_ms"].as_u64().unwrap_or_else(|| panic!("not a lost controller: {report}"));
    assert!(silent_ms >= 100, "called lost after only {silent_ms} ms of silence (the time-out is 100 ms)");
    assert_eq!(
        report["heartbeat"].as_u64(),
        Some(last_beat),
        "it missed beats, or saw one after the last: {report}"
    );
    drop(watcher);
    link.finish();
}

#[test]
fn a_controller_restarted_after_kill_9_starts_cleanly_despite_stale_resources() {
    let link = Link::new("restart");
    let first = link.controller();
    {
        let watcher = link.watcher();
        watcher.wait_alive();
    }
    first.signal(nix::sys::signal::Signal::SIGKILL);
    let (status, _, _) = first.wait(Duration::from_secs(3));
    assert!(!status.success());
    // The dead controller's shared memory is still there...
    let stale = link.shm_files().into_iter().filter(|f| !f.ends_with(".global_mgmt")).count();
    assert!(stale > 0, "kill -9 left nothing behind? then this test proves nothing");
    // ...and a new one must start anyway (it holds the single state publisher the dead one held).
    let second = link.controller();
    let watcher = link.watcher();
    let alive = watcher.wait_alive();
    assert_eq!(alive.mode, 0);
    assert!(alive.all_locked());
    let (status, out, _) = link.executor(1).wait(Duration::from_secs(30));
    assert!(status.success(), "executor on the restarted controller: {out}");
    second.signal(nix::sys::signal::Signal::SIGTERM);
    let (status, _, _) = second.wait(Duration::from_secs(5));
    assert!(status.success());
    drop(watcher);
    link.finish();
}

#[test]
fn sigterm_while_running_locks_the_brakes_and_exits_cleanly() {
    let link = Link::new("sigterm");
    let controller = link.controller();
    let watcher = link.watcher();
    watcher.wait_alive();
    let _executor = link.executor(50);
    watcher.wait_running();
    controller.signal(nix::sys::signal::Signal::SIGTERM);
    let states = watcher.watch(Duration::from_secs(3), |s, _| s.all_locked());
    assert_eq!(states.last().unwrap().released_count(), 0);
    let (status, out, _) = controller.wait(Duration::from_secs(5));
    assert!(status.success(), "controller exit {status:?}");
    assert!(json(&out)["cycles"].as_u64().unwrap() > 10);
    drop(_executor);
    drop(watcher);
    link.finish();
}

#[test]
fn controller_bad_input_is_a_one_line_error_with_exit_2() {
    for args in [
        vec!["controller"],
        vec!["controller", "--sim", "--rate", "0"],
        vec!["controller", "--sim", "--watchdog-ms", "0"],
        vec!["controller", "--sim", "--rate", "20", "--watchdog-ms", "100"],
        vec!["controller", "--port", "/dev/ttyACM0"],
        vec!["controller", "--sim", "--rig-name", "a b"],
        vec!["controller", "--sim", "--ipc-prefix", "a/b"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_rbrps")).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn sigterm_to_the_executor_stops_the_rig_without_a_fault() {
    let link = Link::new("termexec");
    let controller = link.controller();
    let watcher = link.watcher();
    watcher.wait_alive();
    let executor = link.executor(50);
    watcher.watch(Duration::from_secs(10), |s, _| s.last_sequence > 100 && s.released_count() == 2);
    executor.signal(nix::sys::signal::Signal::SIGTERM);
    let (status, out, _) = executor.wait(Duration::from_secs(3));
    assert_eq!(status.code(), Some(1), "{out}");
    assert!(json(&out)["error"].as_str().unwrap().contains("interrupted"), "{out}");
    // The executor stopped the rig on its way out: IDLE, all locked, and it stays so (no watchdog FAULT).
    let states = watcher.watch(Duration::from_secs(1), |s, _| s.mode == 0 && s.all_locked());
    assert!(states.iter().all(|s| s.mode != 4), "a FAULT on the way: {:?}", states.last());
    let later = watcher.watch(Duration::from_secs(1), {
        let start = Instant::now();
        move |_, _| start.elapsed() > WATCHDOG * 3
    });
    assert!(later.iter().all(|s| s.mode == 0 && s.faults == 0), "{:?}", later.last());
    drop(controller);
    drop(watcher);
    link.finish();
}

#[test]
fn an_executor_without_a_controller_reports_it_instead_of_hanging() {
    use rbrps::executor::{Executor, ExecutorError, ExecutorOptions};
    use rbrps::ipc::client::ClientError;
    let link = Link::new("nobody");
    let mut options = ExecutorOptions::new(link.u.settings.clone());
    options.connect_timeout = Duration::from_millis(200);
    let since = Instant::now();
    match Executor::connect(options) {
        Err(ExecutorError::Link(ClientError::NoController { rig, .. })) => assert_eq!(rig, "nobody"),
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("connected to nobody"),
    }
    assert!(since.elapsed() < Duration::from_secs(2));
    link.finish();
}

/// The scheduling policy and real-time priority of a process (`/proc/PID/stat` fields 41 and 40).
fn policy(pid: u32) -> (u32, u32) {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // Fields after the command name, which is in parentheses and may hold spaces.
    let rest: Vec<&str> = stat.rsplit_once(')').unwrap().1.split_whitespace().collect();
    (rest[38].parse().unwrap(), rest[37].parse().unwrap())
}

#[test]
fn the_controller_runs_under_sched_fifo_when_asked() {
    let link = Link::new("rtprio");
    let args = ["controller", "--sim", "--rt-priority", "10"];
    let (status, _, err) =
        link.u.spawn(&[&args[..], &["--max-cycles", "5"]].concat()).wait(Duration::from_secs(10));
    if status.code() == Some(2) {
        // Without the privilege (an ordinary user, a container without CAP_SYS_NICE): one line, what to do.
        assert!(err.contains("--rt-priority") && err.contains("CAP_SYS_NICE"), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        return link.finish();
    }
    assert!(status.success(), "{err}");
    let controller = link.u.spawn(&args);
    let watcher = link.watcher();
    watcher.wait_alive();
    assert_eq!(policy(controller.0.id()), (1, 10), "SCHED_FIFO (policy 1) at priority 10");
    // With the privilege for SCHED_FIFO as root, the zero wake-up latency request is held too.
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } == 0 {
        let open: Vec<_> = std::fs::read_dir(format!("/proc/{}/fd", controller.0.id()))
            .unwrap()
            .filter_map(|e| std::fs::read_link(e.ok()?.path()).ok())
            .collect();
        assert!(open.iter().any(|p| p.as_os_str() == "/dev/cpu_dma_latency"), "{open:?}");
    }
    controller.sigterm();
    assert!(controller.wait(Duration::from_secs(5)).0.success());
    drop(watcher);
    link.finish();
}

#[test]
fn a_spinning_controller_runs_the_trajectory_and_stops_on_sigterm() {
    let link = Link::new("spin");
    let controller = link.u.spawn(&["controller", "--sim", "--spin"]);
    let watcher = link.watcher();
    watcher.wait_alive();
    let (status, out, err) = link.executor(1).wait(Duration::from_secs(30));
    assert!(status.success(), "{out} {err}");
    assert_eq!(json(&out)["final_mode"], "IDLE");
    controller.sigterm();
    assert!(controller.wait(Duration::from_secs(5)).0.success(), "SIGTERM ends the spinning loop too");
    drop(watcher);
    link.finish();
}

/// The demo executor's process is this test binary run again (`common::demo`): its entry point, run
/// only by `common::demo::spawn` (`--ignored`, with the environment that says what to stream).
#[test]
#[ignore = "the demo executor's child process: common::demo::spawn runs it"]
fn demo_executor_child() {
    common::demo::child_main();
}

#[test]
fn the_demo_trajectory_stays_inside_the_stroke_and_within_the_speed_limit() {
    let model = rbrps::model::RobotModel::builtin();
    let mut last: Option<(f64, [f64; 4])> = None;
    for item in common::demo::demo_trajectory(&model, 1) {
        if let rbrps::executor::TrajectoryItem::Setpoint { t_s, lengths } = item {
            for (k, l) in lengths.iter().enumerate() {
                let [lo, hi] = model.legs[k].stroke.to_array();
                assert!((lo..=hi).contains(l));
                if let Some((t0, l0)) = last {
                    assert!((l - l0[k]).abs() / (t_s - t0) <= model.legs[k].speed);
                }
            }
            last = Some((t_s, lengths));
        }
    }
}
