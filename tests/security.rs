//! The rig's security and its stop (issue 25), with real processes over real iceoryx2 on the simulated rig:
//! another local user (`nobody`, through `setpriv`: these tests run as root, as CI does) can write nothing of
//! the rig and cannot keep its controller from starting; a broken segment is named and nothing hangs; the
//! stop works without the link, and no run slips past it; every shutdown signal gives the safe stop at every
//! rate; one robot across the link; the operators' group.

mod common;

use common::maestro_rig::default_plan;
use common::procs::{Proc, Universe, Watcher, json};
use rbrps::ipc::State;
use rbrps::ipc::payload::{Command, CommandKind, sender_id, sender_pid};
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::time::{Duration, Instant};

const NOBODY: &str = "65534";

/// The demo executor's process is this test binary run again (`common::demo`): its entry point, run
/// only by `common::demo::spawn` (`--ignored`, with the environment that says what to stream).
#[test]
#[ignore = "the demo executor's child process: common::demo::spawn runs it"]
fn demo_executor_child() {
    common::demo::child_main();
}

/// Runs `rbrps ARGS` in the universe to its end; the status, stdout, stderr and how long it took.
fn run(u: &Universe, args: &[&str]) -> (ExitStatus, String, String, Duration) {
    u.run(args)
}

/// A copy of the rbrps binary that `nobody` may run (the build directory is under root's home), and
/// commands run as `nobody` with no supplementary group (or with `groups`).
struct Nobody {
    dir: tempfile::TempDir,
}

impl Nobody {
    fn new() -> Self {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::Builder::new().prefix("rbrps-nobody-").tempdir_in("/tmp").unwrap();
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
        std::fs::copy(env!("CARGO_BIN_EXE_rbrps"), dir.path().join("rbrps")).unwrap();
        let home = dir.path().join("home");
        std::fs::create_dir(&home).unwrap();
        std::os::unix::fs::chown(&home, Some(65534), Some(65534)).unwrap();
        Self { dir }
    }

    /// A directory of nobody's own.
    fn home(&self) -> PathBuf {
        self.dir.path().join("home")
    }

    fn command(&self, groups: Option<&str>, program: &str, args: &[&str]) -> std::process::Command {
        let mut c = std::process::Command::new("setpriv");
        c.args(["--reuid", NOBODY, "--regid", NOBODY]);
        match groups {
            Some(g) => c.args(["--groups", g]),
            None => c.arg("--clear-groups"),
        };
        c.arg("--").arg(program).args(args).current_dir(self.dir.path());
        c.stdout(Stdio::piped()).stderr(Stdio::piped());
        c
    }

    /// `rbrps ARGS` as nobody, to its end.
    fn rbrps(&self, groups: Option<&str>, args: &[&str]) -> (ExitStatus, String, String) {
        let exe = self.dir.path().join("rbrps");
        let child = self.command(groups, exe.to_str().unwrap(), args).spawn().unwrap();
        Proc::adopt(child).wait(Duration::from_secs(30))
    }

    /// `rbrps ARGS` as nobody, running.
    fn spawn(&self, args: &[&str]) -> Proc {
        let exe = self.dir.path().join("rbrps");
        Proc::adopt(self.command(None, exe.to_str().unwrap(), args).spawn().unwrap())
    }

    /// A shell script as nobody: its status and output.
    fn sh(&self, script: &str) -> (ExitStatus, String) {
        let out = self.command(None, "sh", &["-c", script]).output().unwrap();
        (
            out.status,
            format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)),
        )
    }
}

/// Removes what the universe of the temporary root `root` left in `/dev/shm`: iceoryx2 keeps a universe's
/// global management segment after its last process, and with a group a segment another operator made (the
/// directory is sticky), so each test's fresh root would leave one more file behind.
fn forget_universe(root: &Path) {
    let Ok(secret) = std::fs::read_to_string(root.join(rbrps::ipc::universe::SECRET_FILE)) else { return };
    let ours = |name: &str| name.starts_with("rbrps.") && name.contains(&format!(".{secret}."));
    for entry in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        if ours(&entry.file_name().to_string_lossy()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// A universe with a simulated-rig controller that is up, and a watcher of its state.
fn start(tag: &str, extra: &[&str]) -> (Universe, Proc, Watcher) {
    common::procs::start_sim(tag, extra)
}

fn end(u: Universe, ctl: Proc, w: Watcher) {
    common::procs::end_sim(u, ctl, w)
}

/// The universe's files in /dev/shm, with their paths.
fn shm_paths(u: &Universe) -> Vec<PathBuf> {
    u.shm_files().into_iter().map(|f| Path::new("/dev/shm").join(f)).collect()
}

fn mode(path: &Path) -> u32 {
    use std::os::unix::fs::MetadataExt;
    std::fs::symlink_metadata(path).unwrap().mode() & 0o7777
}

fn global_mgmt(u: &Universe) -> PathBuf {
    shm_paths(u)
        .into_iter()
        .find(|p| p.to_string_lossy().ends_with(".global_mgmt"))
        .expect("a global segment")
}

/// Waits until the executor `pid` owns the rig and drives it.
fn wait_driving(w: &Watcher, pid: u32) {
    let mut last: Option<State> = None;
    w.watch(Duration::from_secs(30), |s, _| {
        let moving = last.is_some_and(|l| l.targets != s.targets);
        last = Some(*s);
        s.mode == 1 && moving && sender_pid(s.owner) == u64::from(pid)
    });
}

#[test]
fn another_user_can_write_nothing_of_the_rig_and_cannot_reach_its_root() {
    let (u, ctl, w) = start("secwrite", &[]);
    let exec = u.spawn(&["execute", default_plan().to_str().unwrap()]);
    wait_driving(&w, exec.0.id());
    let nobody = Nobody::new();
    let files = shm_paths(&u);
    assert!(files.len() > 5, "the rig's segments: {files:?}");
    for f in &files {
        let m = mode(f);
        assert_eq!(m & 0o077, 0, "{} is mode {m:04o}: other users' bits set", f.display());
    }
    // The attacker's steps of the probe: truncate, overwrite, each segment.
    for f in &files {
        let path = f.display();
        let (status, out) =
            nobody.sh(&format!("(: > '{path}') || exit 3; (printf '\\377' > '{path}') || exit 3"));
        assert_eq!(status.code(), Some(3), "nobody could write {path}: {out}");
    }
    let root = u.root.path().display().to_string();
    // Nobody may create anything in the root, nor read the secret that names the rig's segments.
    let secret = u.root.path().join(rbrps::ipc::universe::SECRET_FILE);
    let (status, out) = nobody.sh(&format!("(touch '{root}/x') || exit 3"));
    assert_eq!(status.code(), Some(3), "nobody wrote in the root: {out}");
    let (status, out) = nobody.sh(&format!("(cat '{}') || exit 3", secret.display()));
    assert_eq!(status.code(), Some(3), "nobody read the secret: {out}");
    // The rig goes on, and the operator still commands it.
    let (status, out, err, _) = run(&u, &["rig", "stop"]);
    assert!(status.success() && out.contains("by the link"), "{out} {err}");
    assert_eq!(exec.wait(Duration::from_secs(10)).0.code(), Some(1));
    end(u, ctl, w);
}

#[test]
fn another_users_controller_of_the_same_rig_name_does_not_keep_ours_from_starting() {
    // The defaults, as the probe used them: nobody's root is /tmp/rbrps-65534, root's /run/rbrps.
    let rig = format!("secdup{}", std::process::id());
    let nobody = Nobody::new();
    let theirs = nobody.spawn(&["controller", "--sim", "--rig-name", &rig]);
    let since = Instant::now();
    while !nobody.rbrps(None, &["rig", "status", "--rig-name", &rig]).0.success() {
        assert!(since.elapsed() < Duration::from_secs(10), "nobody's controller did not come up");
    }
    let ours = Proc::spawn(&["controller".into(), "--sim".into(), "--rig-name".into(), rig.clone()]);
    let mine = |args: &[&str]| {
        let mut all: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        all.extend(["--rig-name".to_string(), rig.clone()]);
        Proc::spawn(&all).wait(Duration::from_secs(30))
    };
    let since = Instant::now();
    let status = loop {
        let (st, out, err) = mine(&["rig", "status", "--json"]);
        if st.success() {
            break json(&out);
        }
        assert!(since.elapsed() < Duration::from_secs(10), "our controller did not come up: {out} {err}");
    };
    assert_eq!(status["controller"]["pid"].as_u64(), Some(u64::from(ours.0.id())), "{status}");
    assert!(status["ipc_prefix"].as_str().unwrap().starts_with("rbrps.u0."), "{status}");
    // Neither sees the other: nobody's status still names nobody's controller.
    let (_, out, _) = nobody.rbrps(None, &["rig", "status", "--json", "--rig-name", &rig]);
    assert_eq!(json(&out)["controller"]["pid"].as_u64(), Some(u64::from(theirs.0.id())), "{out}");
    theirs.sigterm();
    ours.sigterm();
    assert!(ours.wait(Duration::from_secs(10)).0.success());
    assert!(theirs.wait(Duration::from_secs(10)).0.success());
}

#[test]
fn a_root_another_user_made_or_others_can_write_is_refused_naming_path_owner_and_mode() {
    let nobody = Nobody::new();
    let squat = nobody.home().join("squat");
    let (status, out) = nobody.sh(&format!("mkdir -m 755 '{}'", squat.display()));
    assert!(status.success(), "{out}");
    let u = Universe::new("secroot");
    let open = u.root.path().join("open");
    std::fs::create_dir(&open).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o777)).unwrap();
    let link = u.root.path().join("link");
    std::os::unix::fs::symlink(&open, &link).unwrap();
    let cases = [
        (&squat, "belongs to someone else", "nobody (uid 65534)", "0755"),
        (&open, "can be written by other users", "root (uid 0)", "0777"),
        (&link, "is a symbolic link", "root (uid 0)", ""),
    ];
    for (root, problem, owner, mode) in cases {
        let r = root.to_str().unwrap();
        for args in [&["controller", "--sim", "--ipc-root", r][..], &["rig", "status", "--ipc-root", r]] {
            let (status, out, err) = Proc::spawn(&args.iter().map(|a| a.to_string()).collect::<Vec<_>>())
                .wait(Duration::from_secs(20));
            assert_eq!(status.code(), Some(1), "{args:?}: {out} {err}");
            assert_eq!(err.trim_end().lines().count(), 1, "{err}");
            for part in [r, problem, owner, mode] {
                assert!(err.contains(part), "{args:?}: the message does not say '{part}': {err}");
            }
        }
    }
    // nobody's own root is nobody's: root's rbrps refuses to use it, nobody's uses it.
    let (status, out, err) = nobody.rbrps(None, &["rig", "status", "--ipc-root", squat.to_str().unwrap()]);
    assert_eq!(status.code(), Some(1), "{out} {err}");
    assert!(err.contains("no controller answering"), "{err}");
    forget_universe(&squat);
    u.finish();
}

#[test]
fn a_file_another_user_put_under_the_rigs_prefix_is_refused_naming_it() {
    let (u, ctl, w) = start("secsquat", &[]);
    let nobody = Nobody::new();
    // As if the prefix (and its secret) had leaked: a file nobody makes in the shared /dev/shm.
    let planted = Path::new("/dev/shm").join(format!("{}planted", u.prefix));
    let (status, out) = nobody.sh(&format!("printf x > '{}'", planted.display()));
    assert!(status.success(), "{out}");
    let (status, out, err, _) = run(&u, &["rig", "status"]);
    assert_eq!(status.code(), Some(1), "{out} {err}");
    for part in [planted.to_str().unwrap(), "belongs to nobody (uid 65534)", "rm "] {
        assert!(err.contains(part), "'{part}' missing: {err}");
    }
    std::fs::remove_file(&planted).unwrap();
    end(u, ctl, w);
}

/// Every client command against a universe with `broken` broken: exit 1 naming it, within the hang bound.
fn clients_name_the_broken_segment(u: &Universe, broken: &Path) {
    let plan = default_plan().to_str().unwrap();
    for args in [
        &["rig", "status"][..],
        &["rig", "status", "--json"],
        &["rig", "reset"],
        &["execute", plan],
        &["plan", "--from-rig", "--out", "/dev/null"],
    ] {
        let (status, out, err, took) = run(u, args);
        eprintln!("{args:?} with a broken segment: exit {:?} after {} ms", status.code(), took.as_millis());
        assert_eq!(status.code(), Some(1), "{args:?}: {out} {err}");
        assert!(err.contains(broken.to_str().unwrap()), "{args:?}: the message does not name it: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        if args.contains(&"--json") {
            assert!(json(&out)["error"].as_str().unwrap().contains("rm "), "{out}");
        }
    }
}

#[test]
fn a_truncated_or_garbage_segment_is_named_with_what_to_do_and_nothing_hangs() {
    let (u, ctl, w) = start("secbroken", &[]);
    let nobody = Nobody::new();
    let mgmt = global_mgmt(&u);
    let (status, out) = nobody.sh(&format!("(: > '{}') || exit 3", mgmt.display()));
    assert_eq!(status.code(), Some(3), "nobody truncated it: {out}");
    let good = std::fs::read(&mgmt).unwrap();
    // The probe's two attacks, done here by root (nobody cannot): truncated, then 16 bytes of 0xff.
    std::fs::write(&mgmt, b"").unwrap();
    clients_name_the_broken_segment(&u, &mgmt);
    std::fs::write(&mgmt, [0xff; 16]).unwrap();
    clients_name_the_broken_segment(&u, &mgmt);
    std::fs::write(&mgmt, &good).unwrap();
    // A service's segment truncated.
    let dynamic =
        shm_paths(&u).into_iter().find(|p| p.to_string_lossy().ends_with(".dynamic")).expect("a .dynamic");
    let kept = std::fs::read(&dynamic).unwrap();
    std::fs::write(&dynamic, b"").unwrap();
    let (status, _, err, _) = run(&u, &["rig", "status"]);
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains(dynamic.to_str().unwrap()) && err.contains("truncated"), "{err}");
    // A segment truncated under the live controller kills it with SIGBUS when it next touches it (only
    // the operators can do that: the segment is theirs, 0600). Put back, the universe is cleaned up as
    // after a crash.
    std::fs::write(&dynamic, &kept).unwrap();
    drop(w);
    ctl.sigterm();
    let (status, _, err) = ctl.wait(Duration::from_secs(10));
    use std::os::unix::process::ExitStatusExt;
    assert!(status.success() || status.signal() == Some(libc::SIGBUS), "controller: {status:?} {err}");
    u.finish();
}

#[test]
fn rig_stop_stops_a_run_by_the_stop_signal_when_the_link_is_broken() {
    let (u, ctl, w) = start("secsignal", &[]);
    let exec = u.spawn(&["execute", default_plan().to_str().unwrap(), "--json"]);
    let pid = exec.0.id();
    wait_driving(&w, pid);
    let mgmt = global_mgmt(&u);
    let good = std::fs::read(&mgmt).unwrap();
    std::fs::write(&mgmt, b"").unwrap();
    let (status, out, err, took) = run(&u, &["rig", "stop", "--json"]);
    eprintln!("rig stop with the link broken: {} ms (process start included)", took.as_millis());
    assert!(status.success(), "rig stop: {out} {err}");
    let stopped = json(&out);
    assert_eq!(
        (stopped["path"].as_str(), stopped["mode"].as_str()),
        (Some("signal"), Some("IDLE")),
        "{stopped}"
    );
    assert!(stopped["link_error"].as_str().unwrap().contains("truncated"), "{stopped}");
    // The Stop the signal ran is the controller's own, and it ended the executor's run (the controller
    // forgets the stopped run once it falls silent, so the executor's report is the lasting witness).
    let last = *w.watch(Duration::from_secs(5), |s, _| s.stopped() && s.stops > 0).last().unwrap();
    assert_eq!((last.last_stop_by, last.owner), (last.controller, 0), "{last:?}");
    let (status, out, _) = exec.wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(1), "{out}");
    let error = json(&out)["error"].as_str().unwrap().to_string();
    let by = format!("stopped by another sender ({:#x}, process {})", last.controller, ctl.0.id());
    assert!(error.contains(&by), "{out}");
    let (_, text, _, _) = run(&u, &["rig", "stop"]);
    assert!(text.contains("by its stop signal (SIGUSR1 to controller process"), "{text}");
    std::fs::write(&mgmt, &good).unwrap();
    end(u, ctl, w);
}

#[test]
fn no_run_slips_past_a_stop_whenever_it_comes_after_the_executor_started() {
    let (u, ctl, w) = start("secrace", &[]);
    let ports = rbrps::ipc::services::ClientPorts::open(&u.settings.universe().unwrap(), "estop").unwrap();
    let mut raced = 0;
    for delay_ms in (0..=500).step_by(50) {
        let mut exec = common::demo::spawn(&u.settings, 50, 100);
        let pid = u64::from(exec.0.id());
        std::thread::sleep(Duration::from_millis(delay_ms));
        let me = sender_id();
        let answer =
            ports.send_confirmed(Command::new(CommandKind::Stop, me, 1, 0, 0), Duration::from_secs(2));
        let answer = answer.unwrap().expect("the Stop was answered");
        let after_stop = answer.stops;
        // Watch until the executor exits; every state after the Stop is checked.
        let since = Instant::now();
        let mut states = Vec::new();
        let mut second = false;
        while exec.0.try_wait().unwrap().is_none() {
            assert!(
                since.elapsed() < Duration::from_secs(20),
                "the executor did not end after {delay_ms} ms"
            );
            let _ = w.ports.wait_state_event(Duration::from_millis(5));
            while let Some(s) = w.ports.state.receive().unwrap() {
                states.push(*s);
            }
            // One that connected after the Stop may run: stop it too, after a while.
            if !second && since.elapsed() > Duration::from_secs(2) {
                let stop = Command::new(CommandKind::Stop, me, 2, 0, 0);
                ports.send_confirmed(stop, Duration::from_secs(2)).unwrap();
                second = true;
            }
        }
        let (_, out, _) = exec.wait(Duration::from_secs(1));
        let report = json(&out);
        let epoch = report["epoch"].as_u64().expect("the executor connected");
        if epoch < after_stop {
            raced += 1;
            let taken_after =
                states.iter().any(|s| s.stops >= after_stop && s.owner != 0 && sender_pid(s.owner) == pid);
            assert!(!taken_after, "after {delay_ms} ms: the executor took the rig after the Stop: {report}");
            assert!(
                report["error"].as_str().unwrap().contains("stopped by"),
                "after {delay_ms} ms: {report}"
            );
        }
        let done = w.watch(Duration::from_secs(5), |s, _| s.stopped() && s.owner == 0);
        assert_eq!(done.last().unwrap().faults, 0, "{:?}", done.last());
    }
    eprintln!("{raced} of 11 tries stopped an executor that had connected before the Stop");
    assert!(raced >= 5, "too few tries raced the executor's start ({raced}): the test proves little");
    drop(ports);
    end(u, ctl, w);
}

/// The safe stop a shutdown signal must give: the watcher sees every brake locked, and the controller
/// exits 0 naming the signal.
fn signal_gives_the_safe_stop(
    u: &Universe,
    ctl: Proc,
    w: &Watcher,
    signal: nix::sys::signal::Signal,
    what: &str,
) {
    ctl.signal(signal);
    let states = w.watch(Duration::from_secs(5), |s, _| s.stopped() && s.released_count() == 0);
    assert!(states.iter().all(|s| s.released_count() <= 2), "{what}");
    let (status, out, err) = ctl.wait(Duration::from_secs(10));
    assert!(status.success(), "{what}: exit {status:?}: {err}");
    let report = json(&out);
    assert_eq!(report["ended_by"].as_str(), Some(signal.as_str()), "{what}: {report}");
    let _ = u;
}

#[test]
fn sigint_sigterm_and_sighup_give_the_safe_stop_at_every_rate_and_in_every_tick_mode() {
    use nix::sys::signal::Signal::{SIGHUP, SIGINT, SIGTERM};
    let u = Universe::new("secsig");
    let mut cases = Vec::new();
    for rate in ["200", "1000", "2000"] {
        for signal in [SIGINT, SIGTERM, SIGHUP] {
            cases.push((rate, None, signal));
        }
    }
    cases.extend([("1000", Some("--interval-ticks"), SIGHUP), ("1000", Some("--spin"), SIGINT)]);
    for (rate, ticks, signal) in cases {
        let what = format!("{signal} at {rate} Hz {}", ticks.unwrap_or("(precise)"));
        let mut args = vec!["controller", "--sim", "--json", "--rate", rate];
        args.extend(ticks);
        let ctl = u.spawn(&args);
        let w = u.watcher();
        w.wait_alive();
        // Mid-run, two brakes released: the case the probe found unprotected at 1000 Hz.
        let exec = common::demo::spawn(&u.settings, 50, 100);
        w.wait_running();
        signal_gives_the_safe_stop(&u, ctl, &w, signal, &what);
        assert_eq!(exec.wait(Duration::from_secs(10)).0.code(), Some(1), "{what}: the executor goes on?");
    }
    u.finish();
}

#[test]
fn a_controller_started_in_the_background_still_stops_on_ctrl_c() {
    let u = Universe::new("secbg");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.json");
    // A non-interactive shell starts background jobs with SIGINT ignored; the controller must take it back.
    let mut args =
        vec!["controller".to_string(), "--sim".into(), "--json".into(), "--rate".into(), "1000".into()];
    args.extend(u.settings.to_args());
    let script = format!("\"$0\" \"$@\" > '{}' 2>&1 & echo $!", out.display());
    let shell = std::process::Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_rbrps"))
        .args(&args)
        .output()
        .unwrap();
    let pid: i32 = String::from_utf8_lossy(&shell.stdout).trim().parse().unwrap();
    let w = u.watcher();
    w.wait_alive();
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let mask = |key: &str| {
        let line = status.lines().find(|l| l.starts_with(key)).unwrap();
        u64::from_str_radix(line.split_whitespace().nth(1).unwrap(), 16).unwrap()
    };
    let sigint = 1 << (libc::SIGINT - 1);
    assert_eq!((mask("SigIgn:") & sigint, mask("SigCgt:") & sigint), (0, sigint), "{status}");
    let exec = common::demo::spawn(&u.settings, 50, 100);
    w.wait_running();
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), nix::sys::signal::Signal::SIGINT).unwrap();
    w.watch(Duration::from_secs(5), |s, _| s.stopped());
    let since = Instant::now();
    while std::path::Path::new(&format!("/proc/{pid}")).exists() {
        assert!(since.elapsed() < Duration::from_secs(10), "the controller did not end on SIGINT");
        std::thread::sleep(Duration::from_millis(10));
    }
    let text = std::fs::read_to_string(&out).unwrap();
    let report = json(&text[text.find('{').unwrap()..text.rfind('}').unwrap() + 1]);
    assert_eq!(report["ended_by"], "SIGINT", "{text}");
    assert_eq!(exec.wait(Duration::from_secs(10)).0.code(), Some(1));
    drop(w);
    u.finish();
}

#[test]
fn the_stop_signal_runs_the_stop_commands_safe_stop_and_the_controller_goes_on() {
    let (u, ctl, w) = start("secusr1", &[]);
    let exec = common::demo::spawn(&u.settings, 50, 100);
    let pid = exec.0.id();
    w.wait_running();
    ctl.signal(nix::sys::signal::Signal::SIGUSR1);
    let states = w.watch(Duration::from_secs(5), |s, _| s.stopped() && s.stops > 0);
    let last = states.last().unwrap();
    assert_eq!((last.last_stop_by, sender_pid(last.controller)), (last.controller, u64::from(ctl.0.id())));
    // The signal's Stop ended the executor's run (seen while the stopped run was remembered).
    let ended = states.iter().find(|s| s.stopped_owner != 0).expect("a state naming the stopped run");
    assert_eq!((ended.stopped_by, sender_pid(ended.stopped_owner)), (last.controller, u64::from(pid)));
    let (status, out, _) = exec.wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(1));
    assert!(json(&out)["error"].as_str().unwrap().contains("stopped by"), "{out}");
    // The controller goes on beating, and a new run may take the rig.
    let later = w.wait_alive();
    assert!(later.heartbeat > last.heartbeat && later.faults == 0, "{later:?}");
    let (status, out, _) = common::demo::spawn(&u.settings, 1, 100).wait(Duration::from_secs(60));
    assert!(status.success(), "a run after the stop: {out}");
    let (status, out, err) = {
        ctl.sigterm();
        ctl.wait(Duration::from_secs(10))
    };
    assert!(status.success(), "{err}");
    assert_eq!(json(&out)["signal_stops"], 1, "{out}");
    drop(w);
    u.finish();
}

/// A copy of the built-in URDF whose actuators are faster (0.025 m/s instead of 0.020): another robot.
fn faster_robot(dir: &Path) -> (PathBuf, String) {
    let text = rbrps::model::BUILTIN_URDF.replace("velocity=\"0.020\"", "velocity=\"0.025\"");
    let path = common::urdf::write(dir, "fast.urdf", &text);
    let model = rbrps::model::RobotModel::from_urdf_file_or_builtin(Some(&path)).unwrap();
    (path, model.hash())
}

#[test]
fn a_plan_or_a_model_of_another_robot_is_refused_naming_both_hashes() {
    let (u, ctl, w) = start("sechash", &[]);
    let dir = tempfile::tempdir().unwrap();
    let (fast, fast_hash) = faster_robot(dir.path());
    let builtin = rbrps::model::RobotModel::builtin().hash();
    let fast = fast.to_str().unwrap();
    // The probe's case: a plan made for the faster robot, executed with its URDF on the built-in rig.
    let mut plan = json(&std::fs::read_to_string(default_plan()).unwrap());
    plan["model_hash"] = serde_json::json!(fast_hash);
    let plan_path = dir.path().join("fast-plan.json");
    std::fs::write(&plan_path, plan.to_string()).unwrap();
    let both = [&builtin[..16], &fast_hash[..16]];
    for args in [
        vec!["--urdf", fast, "execute", plan_path.to_str().unwrap()],
        vec!["--urdf", fast, "rig", "status"],
        vec!["--urdf", fast, "rig", "reset"],
        vec!["--urdf", fast, "plan", "--from-rig", "--out", "/dev/null"],
    ] {
        let (status, out, err, _) = run(&u, &args);
        assert_eq!(status.code(), Some(1), "{args:?}: {out} {err}");
        assert!(err.contains("drives another robot"), "{args:?}: {err}");
        for h in both {
            assert!(err.contains(h), "{args:?}: the message does not name {h}: {err}");
        }
    }
    let s = w.wait_alive();
    assert_eq!(
        (s.mode, s.last_sequence, s.model_hash_hex()),
        (0, 0, builtin.clone()),
        "nothing was commanded"
    );
    // --urdf on rig is read and checked: a missing or garbage file is bad input; rig stop takes none.
    let garbage = common::urdf::write(dir.path(), "garbage.urdf", "<robot");
    for file in [dir.path().join("missing.urdf"), garbage] {
        let (status, _, err, _) = run(&u, &["--urdf", file.to_str().unwrap(), "rig", "status"]);
        assert_eq!(status.code(), Some(2), "{err}");
    }
    let (status, _, err, _) = run(&u, &["--urdf", fast, "rig", "stop"]);
    assert!(status.code() == Some(2) && err.contains("takes no --urdf"), "{err}");
    let (status, out, _, _) = run(&u, &["--urdf", "urdf/4rbrps.urdf", "rig", "status", "--json"]);
    assert!(status.success(), "{out}");
    assert_eq!(json(&out)["model_hash"].as_str(), Some(builtin.as_str()));
    end(u, ctl, w);
}

#[test]
fn the_heartbeat_follows_a_slow_controllers_rate() {
    let (u, ctl, w) = start("secslow", &["--rate", "10", "--watchdog-ms", "400"]);
    let plan = default_plan().to_str().unwrap();
    // The probe's case: a 20 ms heartbeat against a 10 Hz controller is refused before anything, naming
    // the rate and the shortest that works.
    let (status, out, err, _) = run(&u, &["execute", plan, "--heartbeat-ms", "20"]);
    assert_eq!(status.code(), Some(2), "{out} {err}");
    assert!(err.contains("10 Hz") && err.contains("at least 200 ms"), "{err}");
    // With the default (four cycles), the console follows it and execute gets as far as its checks.
    let (status, out, err, _) = run(&u, &["rig", "status", "--json"]);
    assert!(status.success(), "{err}");
    let status_json = json(&out);
    assert_eq!(status_json["rate_hz"].as_f64().map(f64::round), Some(10.0), "{status_json}");
    assert_eq!(status_json["watchdog_ms"].as_f64().map(f64::round), Some(400.0), "{status_json}");
    let (status, _, err, _) = run(&u, &["rig", "stop"]);
    assert!(status.success(), "{err}");
    let s = w.wait_alive();
    assert_eq!((s.mode, s.faults), (0, 0));
    end(u, ctl, w);
}

#[test]
fn plan_from_the_rig_refuses_while_another_owners_run_moves_it_naming_the_owner() {
    let (u, ctl, w) = start("secfromrig", &[]);
    let exec = u.spawn(&["execute", default_plan().to_str().unwrap()]);
    let pid = exec.0.id();
    wait_driving(&w, pid);
    let (status, out, err, _) = run(&u, &["plan", "--from-rig", "--out", "/dev/null", "--json"]);
    assert_eq!(status.code(), Some(1), "{out} {err}");
    assert!(err.contains(&format!("process {pid}")) && err.contains("in passing"), "{err}");
    assert!(json(&out)["error"].as_str().is_some(), "{out}");
    let (status, _, err, _) = run(&u, &["rig", "stop"]);
    assert!(status.success(), "{err}");
    assert_eq!(exec.wait(Duration::from_secs(10)).0.code(), Some(1));
    end(u, ctl, w);
}

#[test]
fn an_executor_frozen_through_a_stop_says_who_stopped_it() {
    let (u, ctl, w) = start("secfrozen", &[]);
    let exec = u.spawn(&["execute", default_plan().to_str().unwrap(), "--json"]);
    wait_driving(&w, exec.0.id());
    exec.signal(nix::sys::signal::Signal::SIGSTOP);
    let stopper = u.spawn(&["rig", "stop", "--json"]);
    let stopper_pid = stopper.0.id();
    let (status, out, err) = stopper.wait(Duration::from_secs(30));
    assert!(status.success(), "{out} {err}");
    // Frozen for longer than the watchdog time: the controller forgot the stopped run.
    std::thread::sleep(Duration::from_millis(400));
    exec.signal(nix::sys::signal::Signal::SIGCONT);
    let (status, out, err) = exec.wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(1), "{out} {err}");
    assert!(err.contains("stopped by") && !err.contains("code 3"), "{err}");
    assert!(err.contains(&format!("process {stopper_pid}")), "the stopper ({stopper_pid}): {err}");
    end(u, ctl, w);
}

#[test]
fn the_operators_group_reaches_the_rig_and_other_users_do_not() {
    use std::os::unix::fs::MetadataExt;
    let group = "47123";
    let nobody = Nobody::new();
    let root = nobody.dir.path().join("rig");
    let r = root.to_str().unwrap();
    let link = ["--rig-name", "secgroup", "--ipc-root", r, "--ipc-group", group];
    let ctl = Proc::spawn(
        &[&["controller", "--sim"][..], &link].concat().iter().map(|a| a.to_string()).collect::<Vec<_>>(),
    );
    let status = |groups: Option<&str>, extra: &[&str]| {
        let args = [&["rig", "status", "--json"][..], &link[..4], extra].concat();
        nobody.rbrps(groups, &args)
    };
    let since = Instant::now();
    loop {
        let (st, out, err) = status(Some(group), &["--ipc-group", group]);
        if st.success() {
            assert!(json(&out)["ipc_prefix"].as_str().unwrap().starts_with("rbrps.g47123."), "{out}");
            break;
        }
        if since.elapsed() > Duration::from_secs(10) {
            // Dead or alive, what the controller said (it dies of SIGTERM if it was still up).
            ctl.sigterm();
            let (status, _, ctl_err) = ctl.wait(Duration::from_secs(10));
            panic!("a member of the group cannot reach the rig: {err}; the controller: {status} {ctl_err}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let meta = std::fs::metadata(&root).unwrap();
    assert_eq!((meta.gid(), meta.mode() & 0o7777), (47123, 0o2770), "the group's root");
    // A member may stop the rig; somebody outside the group can do nothing, and is told why.
    let (st, out, err) = nobody.rbrps(Some(group), &[&["rig", "stop"][..], &link].concat());
    assert!(st.success() && out.contains("by the link"), "{out} {err}");
    let (st, _, err) = status(None, &["--ipc-group", group]);
    assert!(st.code() == Some(1) && err.contains("not in the operators' group 47123"), "{err}");
    let (st, _, err) = status(None, &[]);
    assert!(st.code() == Some(1) && err.contains(r) && err.contains("belongs to someone else"), "{err}");
    ctl.sigterm();
    assert!(ctl.wait(Duration::from_secs(10)).0.success());
    forget_universe(&root);
}

#[test]
fn a_group_controller_starts_while_members_look_at_the_rig() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let nobody = Nobody::new();
    for round in 0..3 {
        let root = nobody.dir.path().join(format!("race{round}"));
        let link = ["--rig-name", "secrace", "--ipc-root", root.to_str().unwrap(), "--ipc-group", "47123"];
        let status = [&["rig", "status", "--json"][..], &link].concat();
        let looking = AtomicBool::new(true);
        let mut ctl = std::thread::scope(|s| {
            // Members' consoles make their own segments (their own group until they give them to ours)
            // and end, while the controller checks the universe's segments at its start.
            for _ in 0..4 {
                s.spawn(|| {
                    while looking.load(Ordering::Relaxed) {
                        nobody.rbrps(Some("47123"), &status);
                    }
                });
            }
            std::thread::sleep(Duration::from_millis(100));
            let args = [&["controller", "--sim"][..], &link];
            let ctl = Proc::spawn(&args.concat().iter().map(|a| a.to_string()).collect::<Vec<_>>());
            std::thread::sleep(Duration::from_millis(1500));
            looking.store(false, Ordering::Relaxed);
            ctl
        });
        if let Some(status) = ctl.0.try_wait().unwrap() {
            let (_, _, err) = ctl.wait(Duration::from_secs(1));
            panic!("round {round}: the controller ended ({status}): {err}");
        }
        let (st, out, err) = nobody.rbrps(Some("47123"), &status);
        assert!(st.success(), "round {round}: {out} {err}");
        ctl.sigterm();
        assert!(ctl.wait(Duration::from_secs(10)).0.success(), "round {round}");
        forget_universe(&root);
    }
}

#[test]
fn the_secret_appears_whole_when_many_processes_make_it_at_once() {
    use rbrps::ipc::universe::{Owner, SECRET_FILE, euid, secret};
    for round in 0..20 {
        let root = tempfile::tempdir().unwrap();
        let barrier = std::sync::Barrier::new(8);
        let found: Vec<_> = std::thread::scope(|s| {
            let takers: Vec<_> = (0..8)
                .map(|_| {
                    s.spawn(|| {
                        barrier.wait();
                        secret(root.path(), &Owner::User(euid()))
                    })
                })
                .collect();
            takers.into_iter().map(|t| t.join().unwrap()).collect()
        });
        let first = found[0].clone().unwrap_or_else(|e| panic!("round {round}: {e}"));
        assert!(found.iter().all(|f| f.as_ref() == Ok(&first)), "round {round}: {found:?}");
        let names: Vec<_> = std::fs::read_dir(root.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, [SECRET_FILE], "round {round}: no draft is left");
        assert_eq!(std::fs::read_to_string(root.path().join(SECRET_FILE)).unwrap(), first);
    }
}

#[test]
fn a_segment_a_group_member_just_made_is_waited_for_and_one_that_stays_foreign_is_refused() {
    use rbrps::ipc::universe::{HANDOVER, Owner, check_segments};
    let group = rbrps::ipc::OperatorGroup::parse("47124").unwrap();
    let prefix = format!("rbrps.g47124.handover{}.", std::process::id());
    let segment = Path::new("/dev/shm").join(format!("{prefix}node"));
    std::fs::write(&segment, b"x").unwrap();
    // As iceoryx2 leaves a member's fresh segment: the member's own group, until it gives it to ours.
    std::os::unix::fs::chown(&segment, Some(65534), Some(65534)).unwrap();
    let handed = std::thread::spawn({
        let segment = segment.clone();
        move || {
            std::thread::sleep(Duration::from_millis(150));
            std::os::unix::fs::chown(&segment, None, Some(47124)).unwrap();
        }
    });
    let since = Instant::now();
    let owner = Owner::Group(group);
    assert_eq!(check_segments(&prefix, &owner).map_err(|e| e.to_string()), Ok(()));
    assert!(since.elapsed() >= Duration::from_millis(150), "the check waited for the handover");
    handed.join().unwrap();
    std::os::unix::fs::chown(&segment, None, Some(65534)).unwrap();
    let since = Instant::now();
    let refused = check_segments(&prefix, &owner).unwrap_err().to_string();
    std::fs::remove_file(&segment).unwrap();
    assert!(
        refused.contains("belongs to nobody (uid 65534)") && refused.contains(segment.to_str().unwrap()),
        "{refused}"
    );
    assert!(
        since.elapsed() < HANDOVER + Duration::from_secs(1),
        "the wait is bounded: {:?}",
        since.elapsed()
    );
}

#[test]
fn controller_prints_exactly_one_json_object_on_every_path() {
    let u = Universe::new("secjson");
    for args in [
        vec!["controller", "--sim", "--json", "--max-cycles", "5", "--pose", "home"],
        vec!["controller", "--sim", "--json", "--max-cycles", "5", "--pose", "0,0,0.3,0,0,0.01"],
    ] {
        let (status, out, err, _) = run(&u, &args);
        assert!(status.success(), "{args:?}: {err}");
        let report = json(&out);
        assert_eq!(report["cycles"], 5, "{report}");
    }
    let ctl = u.spawn(&["controller", "--sim"]);
    let w = u.watcher();
    w.wait_alive();
    let (status, out, err, _) = run(&u, &["controller", "--sim", "--json", "--pose", "home"]);
    assert_eq!(status.code(), Some(1), "a second controller: {err}");
    assert!(json(&out)["error"].as_str().unwrap().contains("already running"), "{out}");
    let (status, out, _, _) = run(&u, &["controller", "--sim", "--json", "--pose", "0,0,9,0,0,0"]);
    assert_eq!((status.code(), out.as_str()), (Some(2), ""), "bad input prints nothing on stdout");
    drop(w);
    ctl.sigterm();
    let (status, out, _) = ctl.wait(Duration::from_secs(10));
    assert!(status.success());
    assert!(out.is_empty(), "{out}");
    u.finish();
}
