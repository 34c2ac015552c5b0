//! The driver against a scripted port: framing, errors and the link state's rules. The real behaviour is
//! tested on a pseudo-terminal (tests/maestro_pty.rs).

use super::*;
use std::collections::VecDeque;

/// A scripted port: each query written releases the next scripted reply (a list of chunks, or errors).
struct Script {
    written: Vec<u8>,
    script: VecDeque<Vec<io::Result<Vec<u8>>>>,
    incoming: VecDeque<io::Result<Vec<u8>>>,
}

impl Read for Script {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self.incoming.pop_front() {
            None => Err(io::Error::new(io::ErrorKind::TimedOut, "timed out")),
            Some(Err(e)) => Err(e),
            Some(Ok(bytes)) => {
                let n = bytes.len().min(buf.len());
                buf[..n].copy_from_slice(&bytes[..n]);
                if n < bytes.len() {
                    self.incoming.push_front(Ok(bytes[n..].to_vec()));
                }
                Ok(n)
            }
        }
    }
}

impl Write for Script {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.written.extend_from_slice(buf);
        if matches!(buf.first(), Some(0x90 | 0x93 | 0xA1))
            && let Some(reply) = self.script.pop_front()
        {
            self.incoming.extend(reply);
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Port for Script {
    fn bytes_waiting(&mut self) -> io::Result<usize> {
        Ok(self.incoming.iter().map_while(|c| c.as_ref().ok()).map(Vec::len).sum())
    }
    fn set_timeout(&mut self, _: Duration) -> io::Result<()> {
        Ok(())
    }
    fn discard_input(&mut self) -> io::Result<()> {
        self.incoming.clear();
        Ok(())
    }
}

const TIMEOUT: Duration = Duration::from_millis(10);

fn maestro(script: Vec<Vec<io::Result<Vec<u8>>>>) -> Maestro<Script> {
    let port = Script { written: Vec::new(), script: script.into(), incoming: VecDeque::new() };
    Maestro::new(port, Protocol::Compact, TIMEOUT)
}

fn ok(bytes: &[u8]) -> Vec<io::Result<Vec<u8>>> {
    vec![Ok(bytes.to_vec())]
}

fn q(v: u16) -> Pulse {
    Pulse::from_quarter_micros(v).unwrap()
}

/// The probe's reply on the default rig: no errors, every brake at 4000 (0x0FA0).
fn probe_reply() -> Vec<u8> {
    [[0, 0], [0xA0, 0x0F], [0xA0, 0x0F], [0xA0, 0x0F], [0xA0, 0x0F]].concat()
}

/// Steps the resynchronisation until it ends; its outcome.
fn resync_to_the_end(m: &mut Maestro<Script>) -> Resync {
    let give_up = Instant::now() + Duration::from_secs(2);
    loop {
        match m.resync().unwrap() {
            Resync::Draining | Resync::Probing if Instant::now() < give_up => {
                std::thread::sleep(Duration::from_millis(1))
            }
            other => return other,
        }
    }
}

#[test]
fn a_reply_split_across_reads_is_assembled() {
    let mut m = maestro(vec![vec![Ok(vec![0x70]), Ok(vec![0x17])]]);
    assert_eq!(m.get_position(3).unwrap().micros(), 1500.0);
    assert_eq!(m.into_inner().written, [0x90, 0x03]);
}

#[test]
fn a_half_reply_is_a_timeout_that_says_so_and_unverifies_the_link() {
    let mut m = maestro(vec![ok(&[0x70])]);
    let e = m.get_errors().unwrap_err();
    assert!(matches!(e, MaestroError::Timeout { received: 1, expected: 2, .. }), "{e}");
    assert!(e.is_link_failure() && e.breaks_step());
    assert!(!m.in_step());
    let e = m.get_errors().unwrap_err();
    assert!(matches!(e, MaestroError::OutOfStep { command: "Get Errors", .. }), "{e}");
    assert_eq!(m.into_inner().written, [0xA1], "the second query was not sent");
}

#[test]
fn end_of_file_and_broken_pipes_are_disconnections() {
    let mut m = maestro(vec![vec![Ok(vec![])]]);
    assert!(matches!(m.get_moving_state(), Err(MaestroError::Disconnected { .. })));
    let mut m = maestro(vec![vec![Err(io::Error::new(io::ErrorKind::BrokenPipe, "EPIPE"))]]);
    assert!(matches!(m.get_moving_state(), Err(MaestroError::Disconnected { .. })));
    let mut m = maestro(vec![vec![Err(io::Error::from_raw_os_error(5))]]);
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

#[test]
fn while_unverified_only_brakes_low_go_out_and_no_reading_comes_back() {
    let rig = RigFile::default();
    let mut m = maestro(vec![ok(&[0x70])]);
    m.configure(&rig);
    assert!(m.get_position(0).is_err());
    let sent = m.port.written.len();
    assert!(matches!(m.get_position(0), Err(MaestroError::OutOfStep { .. })));
    assert!(matches!(m.begin(Query::Errors), Err(MaestroError::OutOfStep { .. })));
    assert!(matches!(m.set_target(0, q(6000)), Err(MaestroError::OutOfStep { .. })));
    assert!(matches!(m.set_target(4, q(8000)), Err(MaestroError::OutOfStep { .. })), "no release");
    assert!(matches!(m.set_target(0, Pulse::OFF), Err(MaestroError::OutOfStep { .. })), "not configured");
    assert!(matches!(m.set_speed(0, 8), Err(MaestroError::OutOfStep { .. })));
    assert_eq!(m.port.written.len(), sent, "nothing refused was written");
    m.lock_brakes(&rig).unwrap();
    assert_eq!(m.port.written[sent..], [0x9F, 4, 4, 0x20, 0x1F, 0x20, 0x1F, 0x20, 0x1F, 0x20, 0x1F]);
    let mut rig = rig;
    rig.motion.pulses_off_stops_actuator = true;
    m.configure(&rig);
    m.set_target(0, Pulse::OFF).unwrap();
}

#[test]
fn a_probe_answered_exactly_puts_the_link_back_in_step() {
    let rig = RigFile::default();
    let mut m = maestro(vec![ok(&[0x70]), ok(&probe_reply())]);
    m.configure(&rig);
    assert!(m.get_errors().is_err());
    let before = m.port.written.len();
    assert!(matches!(resync_to_the_end(&mut m), Resync::InStep(MaestroErrors(0))));
    assert!(m.in_step());
    // The probe: brakes low, Get Errors, Get Position of each brake channel.
    let probe = [vec![0x9F, 4, 4, 0x20, 0x1F, 0x20, 0x1F, 0x20, 0x1F, 0x20, 0x1F], vec![0xA1]].concat();
    let probe = [probe, vec![0x90, 4, 0x90, 5, 0x90, 6, 0x90, 7]].concat();
    assert_eq!(m.port.written[before..], probe);
    assert_eq!(m.confirmed_writes(), m.writes() - 1, "the brakes before the probe are applied");
}

#[test]
fn a_probe_with_a_byte_too_many_too_few_or_a_brake_high_drains_again() {
    let mut extra = probe_reply();
    extra.push(0);
    let mut high = probe_reply();
    high[4..6].copy_from_slice(&8000u16.to_le_bytes());
    let short = probe_reply()[1..].to_vec();
    for (reply, what) in [(extra, "extra"), (short, "short"), (high, "high")] {
        let mut m = maestro(vec![ok(&[0x70]), ok(&reply)]);
        m.configure(&RigFile::default());
        assert!(m.get_errors().is_err());
        let outcome = resync_to_the_end(&mut m);
        let failed = match &outcome {
            Resync::ProbeFailed(e) => e,
            other => panic!("{what}: {other:?}"),
        };
        let kind_ok = match what {
            "extra" => matches!(failed, MaestroError::Unsolicited { .. }),
            "short" => matches!(failed, MaestroError::Timeout { received: 9, expected: 10, .. }),
            _ => matches!(failed, MaestroError::Implausible { channel: Some(5), .. }),
        };
        assert!(kind_ok, "{what}: {failed}");
        assert!(!m.in_step(), "{what}");
    }
}

#[test]
fn bytes_before_or_after_a_reply_break_the_step() {
    let mut m = maestro(vec![]);
    m.port.incoming.push_back(Ok(vec![0x55]));
    assert!(matches!(m.get_errors(), Err(MaestroError::Unsolicited { bytes: 1, .. })));
    assert!(!m.in_step());
    assert_eq!(m.into_inner().written, [] as [u8; 0], "the query was not sent");
    // A doubled reply: the first copy answers, the second is caught.
    let mut m = maestro(vec![ok(&[0, 0, 0, 0])]);
    assert!(matches!(m.get_errors(), Err(MaestroError::Unsolicited { bytes: 2, .. })));
}

#[test]
fn implausible_replies_break_the_step() {
    let rig = RigFile::default();
    // Below the calibrated 4000; a brake at neither level; error bits the card never sets; an input > 1023.
    let mut m = maestro(vec![ok(&3000u16.to_le_bytes())]);
    m.configure(&rig);
    let e = m.get_position(1).unwrap_err();
    assert!(matches!(e, MaestroError::Implausible { channel: Some(1), .. }), "{e}");
    assert!(e.to_string().contains("outside the calibrated range"), "{e}");
    let mut m = maestro(vec![ok(&6000u16.to_le_bytes())]);
    m.configure(&rig);
    assert!(matches!(m.get_position(5), Err(MaestroError::Implausible { channel: Some(5), .. })));
    let mut m = maestro(vec![ok(&[0, 0x40])]);
    assert!(matches!(m.get_errors(), Err(MaestroError::Implausible { channel: None, .. })));
    let mut m = maestro(vec![ok(&[0, 0x04])]);
    assert!(matches!(m.read_input(8), Err(MaestroError::Implausible { .. })));
    assert!(!m.in_step());
}

#[test]
fn a_reading_off_the_ramp_is_refused() {
    let rig = RigFile::default();
    let mut m = maestro(vec![ok(&5484u16.to_le_bytes()), ok(&6962u16.to_le_bytes())]);
    m.configure(&rig);
    m.set_speed(0, 8).unwrap();
    m.set_target(0, q(5484)).unwrap();
    assert_eq!(m.get_position(0).unwrap(), q(5484));
    // Another leg's pulse, 1478 quarter-µs away, 2 ms later: the card cannot have ramped there.
    let e = m.get_position(0).unwrap_err();
    assert!(e.to_string().contains("off the ramp"), "{e}");
}

#[test]
fn begin_and_poll_never_block() {
    let mut m = maestro(vec![ok(&[0x70, 0x17])]);
    m.begin(Query::Position(0)).unwrap();
    assert!(matches!(m.begin(Query::Errors), Err(MaestroError::QueryPending { .. })));
    assert_eq!(m.poll().unwrap(), Some(Answer::Pulse(q(6000))));
    assert!(!m.is_pending());
    // No reply yet: `None` until the time-out, then a time-out.
    let mut m = maestro(vec![]);
    m.begin(Query::Errors).unwrap();
    assert_eq!(m.poll().unwrap(), None);
    std::thread::sleep(TIMEOUT);
    assert!(matches!(m.poll(), Err(MaestroError::Timeout { received: 0, .. })));
}
