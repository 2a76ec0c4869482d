//! Telemetry CSV and the candump-format bus log, written by a background thread.
//!
//! The cycle only copies a fixed-size record into a bounded channel (`sync_channel`, whose
//! buffer is allocated once), so the 1 kHz path neither allocates nor blocks on the disk. If the
//! writer ever falls behind by the whole buffer, the records that did not fit are counted and the
//! count is reported at exit (never silently lost).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

use uwml_can::Frame;

/// One telemetry row (one cycle).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Row {
    /// Cycle index k.
    pub cycle: u64,
    /// Time since the start of the cyclic phase, t = k·h [s].
    pub t: f64,
    /// Phase: 0 approach, 1 gait, 2 stop/dwell.
    pub phase: u8,
    /// Supervisor state code (0 running, 1 holding, 2 stopping, 3 safe).
    pub state: u8,
    /// Measured joint position [rad].
    pub q: [f64; 3],
    /// Measured joint velocity [rad/s].
    pub dq: [f64; 3],
    /// Reference joint position [rad].
    pub q_ref: [f64; 3],
    /// Commanded joint torque (after limits) [N·m].
    pub tau: [f64; 3],
    /// Observer's lumped-uncertainty estimate x̂3 [rad/s²] (NaN where the controller has none).
    pub x3_hat: [f64; 3],
    /// Adaptive gain L (NaN where the controller has none).
    pub l: [f64; 3],
    /// SYNC k → last TPDO1 of SYNC k [µs] (NaN when missing).
    pub sync_to_tpdo_us: f64,
    /// |SYNC interval − period| [µs] (NaN at k = 0 and in lock-step).
    pub period_error_us: f64,
    /// Compute time from the last TPDO1 to the RPDOs written [µs].
    pub compute_us: f64,
    /// This cycle was missed.
    pub missed: bool,
}

/// The CSV header matching [`Row`]: every column with its unit, as in the plant's `truth.csv`
/// (`cycle` is the name of the cycle column in both; `L` is dimensionless).
pub const CSV_HEADER: &str = "cycle,t_s,phase,state,q1_rad,q2_rad,q3_rad,\
dq1_rad_s,dq2_rad_s,dq3_rad_s,q_ref1_rad,q_ref2_rad,q_ref3_rad,tau1_nm,tau2_nm,tau3_nm,\
x3_hat1_rad_s2,x3_hat2_rad_s2,x3_hat3_rad_s2,L1,L2,L3,\
sync_to_tpdo_us,period_error_us,compute_us,missed";

fn write_row(w: &mut impl Write, r: &Row) -> std::io::Result<()> {
    write!(w, "{},{:.6},{},{}", r.cycle, r.t, r.phase, r.state)?;
    for v in [r.q, r.dq, r.q_ref, r.tau, r.x3_hat, r.l] {
        for x in v {
            write!(w, ",{x:.9e}")?;
        }
    }
    writeln!(
        w,
        ",{:.1},{:.1},{:.1},{}",
        r.sync_to_tpdo_us,
        r.period_error_us,
        r.compute_us,
        u8::from(r.missed)
    )
}

/// One bus-log entry: a frame and the wall time it was seen [µs since the epoch].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogEntry {
    /// Time [µs since the Unix epoch, or the virtual time in lock-step].
    pub time_us: u64,
    /// The frame.
    pub frame: Frame,
}

/// Format one frame as a `candump -l` line: `(SEC.USEC) IFACE ID#DATA`.
pub fn candump_line(w: &mut impl Write, iface: &str, e: &LogEntry) -> std::io::Result<()> {
    let f = &e.frame;
    write!(
        w,
        "({}.{:06}) {} ",
        e.time_us / 1_000_000,
        e.time_us % 1_000_000,
        iface
    )?;
    if f.extended {
        write!(w, "{:08X}#", f.id)?;
    } else {
        write!(w, "{:03X}#", f.id)?;
    }
    if f.rtr {
        write!(w, "R")?;
    } else {
        for b in f.payload() {
            write!(w, "{b:02X}")?;
        }
    }
    writeln!(w)
}

enum Record {
    Row(Row),
    Frame(LogEntry),
}

/// Sink for telemetry rows and bus-log frames; cheap to call from the cycle.
pub struct Recorder {
    tx: Option<SyncSender<Record>>,
    handle: Option<JoinHandle<std::io::Result<()>>>,
    dropped: Arc<AtomicU64>,
    want_rows: bool,
    want_frames: bool,
}

/// What the recorder wrote.
#[derive(Clone, Debug, Default)]
pub struct RecorderSummary {
    /// Records that did not fit into the channel (0 in a healthy run).
    pub dropped: u64,
    /// I/O error of the writer thread, if any.
    pub error: Option<String>,
}

/// A telemetry or bus-log file could not be created.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    /// Its directory could not be created.
    #[error("{}: cannot create directory: {source}", dir.display())]
    Directory {
        /// The directory.
        dir: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The writer thread could not be started.
    #[error("cannot start the telemetry writer: {0}")]
    Thread(std::io::Error),
    /// The file could not be created.
    #[error("{}: cannot create: {source}", path.display())]
    Create {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

impl Recorder {
    /// A recorder writing rows to `telemetry` and frames to `bus_log` (either optional), on a
    /// channel of `capacity` records. Files are created here, so a bad path fails before boot.
    pub fn new(
        telemetry: Option<&Path>,
        bus_log: Option<&Path>,
        iface: &str,
        capacity: usize,
    ) -> Result<Recorder, TelemetryError> {
        let open = |p: &Path| -> Result<BufWriter<File>, TelemetryError> {
            if let Some(dir) = p.parent() {
                if !dir.as_os_str().is_empty() {
                    std::fs::create_dir_all(dir).map_err(|source| TelemetryError::Directory {
                        dir: dir.to_path_buf(),
                        source,
                    })?;
                }
            }
            File::create(p)
                .map(|f| BufWriter::with_capacity(1 << 16, f))
                .map_err(|source| TelemetryError::Create {
                    path: p.to_path_buf(),
                    source,
                })
        };
        let mut tele = telemetry.map(open).transpose()?;
        let mut log = bus_log.map(open).transpose()?;
        let want_rows = tele.is_some();
        let want_frames = log.is_some();
        if !want_rows && !want_frames {
            return Ok(Recorder {
                tx: None,
                handle: None,
                dropped: Arc::new(AtomicU64::new(0)),
                want_rows,
                want_frames,
            });
        }
        let (tx, rx): (SyncSender<Record>, Receiver<Record>) = sync_channel(capacity.max(1));
        let iface = iface.to_string();
        let tpath: Option<PathBuf> = telemetry.map(Path::to_path_buf);
        let handle = std::thread::Builder::new()
            .name("uwml-rt-writer".into())
            .spawn(move || -> std::io::Result<()> {
                if let Some(w) = tele.as_mut() {
                    writeln!(w, "{CSV_HEADER}")?;
                }
                for rec in rx {
                    match rec {
                        Record::Row(r) => {
                            if let Some(w) = tele.as_mut() {
                                write_row(w, &r)?;
                            }
                        }
                        Record::Frame(e) => {
                            if let Some(w) = log.as_mut() {
                                candump_line(w, &iface, &e)?;
                            }
                        }
                    }
                }
                if let Some(w) = tele.as_mut() {
                    w.flush()?;
                }
                if let Some(w) = log.as_mut() {
                    w.flush()?;
                }
                let _ = tpath;
                Ok(())
            })
            .map_err(TelemetryError::Thread)?;
        Ok(Recorder {
            tx: Some(tx),
            handle: Some(handle),
            dropped: Arc::new(AtomicU64::new(0)),
            want_rows,
            want_frames,
        })
    }

    fn push(&self, r: Record) {
        if let Some(tx) = &self.tx {
            match tx.try_send(r) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                    self.dropped.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    }

    /// Record a telemetry row (no-op without a telemetry file).
    pub fn row(&self, r: &Row) {
        if self.want_rows {
            self.push(Record::Row(*r));
        }
    }

    /// Record a frame (no-op without a bus log).
    pub fn frame(&self, time_us: u64, f: &Frame) {
        if self.want_frames {
            self.push(Record::Frame(LogEntry { time_us, frame: *f }));
        }
    }

    /// Whether frames are being logged.
    pub fn logs_frames(&self) -> bool {
        self.want_frames
    }

    /// Close the channel, wait for the writer, and report.
    pub fn finish(mut self) -> RecorderSummary {
        self.tx = None;
        let error = match self.handle.take().map(|h| h.join()) {
            Some(Ok(Ok(()))) | None => None,
            Some(Ok(Err(e))) => Some(format!("telemetry/bus log write failed: {e}")),
            Some(Err(_)) => Some("telemetry writer thread panicked".into()),
        };
        RecorderSummary {
            dropped: self.dropped.load(Ordering::Relaxed),
            error,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candump_format() {
        let mut out = Vec::new();
        let f = Frame::new(0x181, &[1, 2, 0xAB]).unwrap();
        candump_line(
            &mut out,
            "vcan0",
            &LogEntry {
                time_us: 12_000_345,
                frame: f,
            },
        )
        .unwrap();
        let s = Frame::new(0x80, &[]).unwrap();
        candump_line(
            &mut out,
            "vcan0",
            &LogEntry {
                time_us: 1,
                frame: s,
            },
        )
        .unwrap();
        let e = Frame::new_extended(0x1ABCDE, &[0xFF]).unwrap();
        candump_line(
            &mut out,
            "can0",
            &LogEntry {
                time_us: 0,
                frame: e,
            },
        )
        .unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "(12.000345) vcan0 181#0102AB\n(0.000001) vcan0 080#\n(0.000000) can0 001ABCDE#FF\n"
        );
    }

    #[test]
    fn recorder_writes_rows_and_frames() {
        let dir = std::env::temp_dir().join(format!("uwml_rt_rec_{}", std::process::id()));
        let t = dir.join("t.csv");
        let b = dir.join("b.log");
        let rec = Recorder::new(Some(&t), Some(&b), "vcan0", 1024).unwrap();
        for k in 0..100 {
            rec.row(&Row {
                cycle: k,
                t: k as f64 * 1e-3,
                ..Row::default()
            });
            rec.frame(k, &Frame::new(0x80, &[]).unwrap());
        }
        let s = rec.finish();
        assert!(s.error.is_none());
        let csv = std::fs::read_to_string(&t).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(s.dropped, 0);
        assert_eq!(lines.len(), 101);
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(lines[0].split(',').count(), lines[1].split(',').count());
        let log = std::fs::read_to_string(&b).unwrap();
        assert!(log.starts_with("(0.000000) vcan0 080#\n"));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bad_path_is_an_error() {
        let e = Recorder::new(
            Some(Path::new("/proc/definitely/not/here.csv")),
            None,
            "x",
            4,
        );
        assert!(e.is_err());
    }
}
