//! Real-time settings for the controller process (Linux): `SCHED_FIFO` at a given priority and the process's
//! memory locked in RAM, so that the 200 Hz loop is neither preempted by ordinary processes nor stalled by a
//! page fault; and a zero wake-up latency request (`/dev/cpu_dma_latency`, the kernel's PM QoS interface, as
//! `cyclictest` uses it) that keeps idle CPUs out of deep sleep while it is held, so that an event wakes its
//! receiver in microseconds. Measured effect on the development VM: docs/ipc.md.
//!
//! It knows the kernel's scheduling calls and nothing of the controller; failures are values (no permission
//! is the usual one) with what to do about them.

use thiserror::Error;

/// The priorities `SCHED_FIFO` takes.
pub const PRIORITIES: std::ops::RangeInclusive<i32> = 1..=99;

/// Why real-time scheduling could not be had.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum RealtimeError {
    /// The priority asked for is outside [`PRIORITIES`]; nothing was changed.
    #[error("real-time priority {priority} is outside 1..99")]
    Range {
        /// The priority asked for.
        priority: i32,
    },
    /// `sched_setscheduler` refused `SCHED_FIFO` (usually no permission); nothing was changed.
    #[error(
        "cannot switch to SCHED_FIFO priority {priority}: {message} (run as root, grant CAP_SYS_NICE, or raise \
         the user's rtprio limit in /etc/security/limits.conf)"
    )]
    Scheduler {
        /// The priority asked for.
        priority: i32,
        /// The OS error's message.
        message: String,
    },
    /// `mlockall` failed (usually no permission or too low a memlock limit); the process is already under
    /// `SCHED_FIFO` then.
    #[error(
        "cannot lock the controller's memory: {message} (run as root, grant CAP_IPC_LOCK, or raise the user's \
         memlock limit)"
    )]
    LockMemory {
        /// The OS error's message.
        message: String,
    },
    /// [`PM_QOS_PATH`] could not be opened for writing or written to.
    #[error("cannot hold a zero wake-up latency on {PM_QOS_PATH}: {message} (it needs root or write access)")]
    CpuLatency {
        /// The OS error's message.
        message: String,
    },
}

/// The kernel's CPU wake-up latency request (PM QoS): the request holds while the file stays open.
pub const PM_QOS_PATH: &str = "/dev/cpu_dma_latency";

/// Asks every CPU to wake within 0 µs (no deep idle states) for as long as the returned file is open. The
/// request is machine-wide: it speeds up the wake-ups of every process, the executor's too.
pub fn hold_zero_wakeup_latency() -> Result<std::fs::File, RealtimeError> {
    use std::io::Write;
    let err = |e: std::io::Error| RealtimeError::CpuLatency { message: e.to_string() };
    let mut file = std::fs::OpenOptions::new().write(true).open(PM_QOS_PATH).map_err(err)?;
    file.write_all(&0i32.to_ne_bytes()).map_err(err)?;
    Ok(file)
}

/// Puts the calling process (and every thread it starts afterwards) under `SCHED_FIFO` at `priority` and
/// locks its current and future memory.
pub fn make_realtime(priority: i32) -> Result<(), RealtimeError> {
    if !PRIORITIES.contains(&priority) {
        return Err(RealtimeError::Range { priority });
    }
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: plain system calls on this process with a valid parameter block.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
        let message = std::io::Error::last_os_error().to_string();
        return Err(RealtimeError::Scheduler { priority, message });
    }
    // SAFETY: as above.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
        let message = std::io::Error::last_os_error().to_string();
        return Err(RealtimeError::LockMemory { message });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priorities_outside_the_fifo_range_are_refused_before_any_call() {
        for p in [0, 100, -1] {
            assert_eq!(make_realtime(p), Err(RealtimeError::Range { priority: p }));
        }
    }
}
