//! The host side of real time: absolute-deadline sleeping, SCHED_FIFO, mlockall, and signals.
//!
//! Each call reports what it achieved instead of failing, because an unprivileged run (CI, a
//! laptop) must still work and say plainly that it is not real-time.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A point on CLOCK_MONOTONIC [ns].
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    (ts.tv_sec as u64) * 1_000_000_000 + ts.tv_nsec as u64
}

/// Wall-clock time [µs since the Unix epoch], for log time stamps.
pub fn realtime_us() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: as above, CLOCK_REALTIME.
    unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut ts) };
    (ts.tv_sec as u64) * 1_000_000 + (ts.tv_nsec as u64) / 1000
}

/// Sleep until the absolute CLOCK_MONOTONIC time `t_ns` (clock_nanosleep, TIMER_ABSTIME), so
/// errors do not accumulate from cycle to cycle. Returns at once if `t_ns` has passed.
pub fn sleep_until_ns(t_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (t_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (t_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        // EINTR (a signal): sleep again towards the same absolute time.
        if r != libc::EINTR {
            break;
        }
    }
}

/// Sleep until `t_ns` [CLOCK_MONOTONIC] in two stages: [`sleep_until_ns`] to `t_ns − spin_ns`,
/// then read the clock in a loop until `t_ns`. A timer wake-up on a VM (or a CPU in a deep idle
/// state) comes late by the idle exit and the host's scheduling; the spin covers that margin with
/// a running CPU, so the wake-up is as late as the clock read, not the timer. Costs `spin_ns` of
/// CPU per cycle. `spin_ns = 0` is the plain absolute sleep. Returns at once if `t_ns` has passed.
pub fn sleep_until_ns_hybrid(t_ns: u64, spin_ns: u64) {
    if spin_ns == 0 {
        sleep_until_ns(t_ns);
        return;
    }
    let coarse = t_ns.saturating_sub(spin_ns);
    if monotonic_ns() < coarse {
        sleep_until_ns(coarse);
    }
    while monotonic_ns() < t_ns {
        std::hint::spin_loop();
    }
}

/// While alive, asks the kernel's CPU-idle governor (PM QoS, `/dev/cpu_dma_latency`) to keep
/// every CPU's idle exit latency at or below the requested bound; dropping it (closing the file)
/// withdraws the request. With 0 µs the CPUs poll instead of halting when idle, so a timer or a
/// cross-CPU wake-up (a bus peer woken by our write) does not wait for a halted CPU — the
/// standard setting of real-time Linux hosts (cyclictest does the same).
#[derive(Debug)]
pub struct CpuLatencyRequest {
    _file: std::fs::File,
    /// The bound requested [µs].
    pub latency_us: u32,
}

/// A real-time request the system refused (none of them is fatal to `uwml rt` except the
/// signal handler).
#[derive(Debug, thiserror::Error)]
pub enum RtosError {
    /// /dev/cpu_dma_latency could not be opened or written.
    #[error("CPU latency request refused: {path}: {source}")]
    CpuLatency {
        /// The PM QoS file.
        path: &'static str,
        /// Why.
        source: std::io::Error,
    },
    /// The CPU number is beyond the kernel's CPU set.
    #[error("CPU {cpu}: beyond CPU_SETSIZE")]
    NoSuchCpu {
        /// The CPU asked for.
        cpu: usize,
    },
    /// sched_setaffinity refused.
    #[error("pinning to CPU {cpu} refused: {source}")]
    Pin {
        /// The CPU asked for.
        cpu: usize,
        /// Why.
        source: std::io::Error,
    },
    /// A signal handler could not be installed.
    #[error("cannot install a handler for signal {sig}: {source}")]
    Signal {
        /// The signal number.
        sig: i32,
        /// Why.
        source: std::io::Error,
    },
}

/// Request a CPU idle exit latency of at most `latency_us` [µs] for as long as the returned
/// guard lives. Refused (no such file, not permitted) → the reason, not fatal.
pub fn request_cpu_latency(latency_us: u32) -> Result<CpuLatencyRequest, RtosError> {
    use std::io::Write;
    let path = "/dev/cpu_dma_latency";
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|source| RtosError::CpuLatency { path, source })?;
    // The interface takes a native-endian s32 (binary) and holds it while the file is open.
    let v = i32::try_from(latency_us).unwrap_or(i32::MAX);
    f.write_all(&v.to_ne_bytes())
        .map_err(|source| RtosError::CpuLatency { path, source })?;
    Ok(CpuLatencyRequest {
        _file: f,
        latency_us,
    })
}

/// What [`enter_realtime`] achieved.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RealtimeStatus {
    /// SCHED_FIFO granted at this priority.
    pub fifo_priority: Option<i32>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE) succeeded.
    pub memory_locked: bool,
    /// Why each part failed, for the operator.
    pub notes: Vec<String>,
}

impl RealtimeStatus {
    /// One line for the operator.
    pub fn describe(&self) -> String {
        let mut s = match self.fifo_priority {
            Some(p) => format!("SCHED_FIFO priority {p}"),
            None => "normal scheduling (SCHED_OTHER)".to_string(),
        };
        s.push_str(if self.memory_locked {
            ", memory locked"
        } else {
            ", memory not locked"
        });
        if !self.notes.is_empty() {
            s.push_str(" — ");
            s.push_str(&self.notes.join("; "));
        }
        s
    }
}

/// Ask for SCHED_FIFO at `priority` (1–99) for the calling thread and lock all memory.
/// Either may be refused (no CAP_SYS_NICE / RLIMIT_RTPRIO / RLIMIT_MEMLOCK): reported, not fatal.
pub fn enter_realtime(priority: i32) -> RealtimeStatus {
    let mut notes = Vec::new();
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: valid pointer to a sched_param; 0 = the calling thread.
    let fifo = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0;
    if !fifo {
        notes.push(format!(
            "SCHED_FIFO refused ({}): run as root or grant CAP_SYS_NICE / rtprio in limits.conf",
            std::io::Error::last_os_error()
        ));
    }
    // SAFETY: plain system call without pointers.
    let locked = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0;
    if !locked {
        notes.push(format!(
            "mlockall refused ({}): raise RLIMIT_MEMLOCK (ulimit -l) for page-fault-free cycles",
            std::io::Error::last_os_error()
        ));
    }
    RealtimeStatus {
        fifo_priority: fifo.then_some(priority),
        memory_locked: locked,
        notes,
    }
}

/// Online CPUs of the machine (not of this thread's affinity, which may be one core), ≥ 1.
pub fn online_cpus() -> libc::c_long {
    // SAFETY: sysconf has no preconditions.
    unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }.max(1)
}

/// Pin the calling thread to `cpu`. Refused (no such CPU, cpuset) → the reason, not fatal.
pub fn pin_to_cpu(cpu: usize) -> Result<(), RtosError> {
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET writes inside it for cpu < CPU_SETSIZE.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if cpu >= libc::CPU_SETSIZE as usize {
            return Err(RtosError::NoSuchCpu { cpu });
        }
        libc::CPU_SET(cpu, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(RtosError::Pin {
                cpu,
                source: std::io::Error::last_os_error(),
            });
        }
    }
    Ok(())
}

/// Undo [`enter_realtime`]'s scheduling for the calling thread (after the cyclic phase), so
/// report writing does not run at real-time priority.
pub fn leave_realtime() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: valid pointer to a sched_param; 0 = the calling thread.
    unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) };
    // SAFETY: plain system call.
    unsafe { libc::munlockall() };
}

/// A flag raised by SIGINT or SIGTERM. The loop polls it once per cycle and then stops the leg
/// cleanly (quick stop with brake) instead of dying with the drives enabled.
pub fn stop_flag() -> Result<Arc<AtomicBool>, RtosError> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&flag))
            .map_err(|source| RtosError::Signal { sig, source })?;
    }
    Ok(flag)
}

/// Whether the stop flag is raised.
pub fn stop_requested(flag: &AtomicBool) -> bool {
    flag.load(Ordering::Relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_sleep_does_not_return_early() {
        let t0 = monotonic_ns();
        let target = t0 + 2_000_000;
        sleep_until_ns(target);
        assert!(monotonic_ns() >= target);
        // A past deadline returns at once (no timing assert beyond "it returns").
        sleep_until_ns(t0);
    }

    #[test]
    fn hybrid_sleep_does_not_return_early() {
        for spin in [0, 200_000, 5_000_000] {
            let target = monotonic_ns() + 1_000_000;
            sleep_until_ns_hybrid(target, spin);
            assert!(monotonic_ns() >= target, "spin {spin} ns");
        }
        // Past deadlines return at once, with and without the spin.
        sleep_until_ns_hybrid(monotonic_ns() - 1, 100_000);
        sleep_until_ns_hybrid(0, 0);
    }

    #[test]
    fn cpu_latency_request_is_granted_or_says_why() {
        match request_cpu_latency(0) {
            Ok(g) => assert_eq!(g.latency_us, 0),
            Err(e) => assert!(e.to_string().contains("/dev/cpu_dma_latency"), "{e}"),
        }
    }

    #[test]
    fn realtime_status_is_described() {
        let s = RealtimeStatus {
            fifo_priority: None,
            memory_locked: false,
            notes: vec!["x".into()],
        };
        assert!(s.describe().contains("SCHED_OTHER"));
        assert!(s.describe().contains("not locked"));
    }
}
