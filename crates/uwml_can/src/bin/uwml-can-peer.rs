//! `uwml-can-peer`: a small Rust CAN client for tests and benchmarks of the bus (any URI).
//!
//! Frames carry a sequence number (u32 little-endian in bytes 0–3) so order and loss are checked:
//! - `echo --bus URI --count N [--reply-id ID]`: receive N frames, check their sequence numbers
//!   are 0, 1, 2, … and send each back at once with the reply id (default 0x181) and the same data;
//!   the frames read together are echoed in one batch (one write).
//! - `send --bus URI --count N [--id ID] [--batch B] [--interval-us US]`: send N frames in batches.
//! - `recv --bus URI --count N`: receive N frames and check their order.
//! - `ping --bus URI --count N [--id ID] [--reply-id ID]`: send frame k, wait for its echo (the
//!   reply id, same sequence number), N times; prints the round trip median/p99/max in µs and
//!   the raw samples to `--samples FILE` if given (one µs value a line).
//!
//! Prints one summary line (stdout) and exits 0 when every frame arrived in order, 1 otherwise,
//! 2 on bad arguments (`uwml-can-peer --help`; the conventions of `uwml_can::cli`).
// Units are written in brackets after a description ("[µs]"), as clap shows them in --help;
// rustdoc would take them for links.
#![allow(rustdoc::broken_intra_doc_links)]

use std::time::{Duration, Instant};

use uwml_can::cli::{self, number, Verbosity};
use uwml_can::{open, CanBus, Frame};

/// What the peer does.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Receive N frames, check their order, send each back with the reply id
    Echo,
    /// Send N frames in batches
    Send,
    /// Receive N frames and check their order
    Recv,
    /// Send frame k, wait for its echo, N times; print the round-trip times
    Ping,
}

/// `uwml-can-peer MODE --bus URI --count N [options]`.
#[derive(clap::Parser, Debug)]
#[command(
    name = "uwml-can-peer",
    version,
    args_override_self = true,
    about = "A small CAN client for tests and benchmarks of the bus (any URI). Frames carry \
                   a sequence number (u32 little-endian in bytes 0–3) so order and loss are \
                   checked; prints one summary line (stdout) and exits 0 when every frame arrived \
                   in order, 1 otherwise, 2 on bad arguments."
)]
struct Args {
    /// What to do
    #[arg(value_enum)]
    mode: Mode,
    /// socketcan://IFACE, socketcand://HOST:PORT/CHANNEL or mem://NAME
    #[arg(long, value_name = "URI")]
    bus: String,
    /// Frames to send, receive or ping [frames]
    #[arg(long, value_name = "N", default_value_t = 0,
          allow_hyphen_values = true, value_parser = number("--count", 0u64, u64::MAX, false, "frames"))]
    count: u64,
    /// CAN id of the frames sent (decimal or 0x hex), a standard id 0–0x7FF
    #[arg(long, value_name = "ID", default_value = "0x201", value_parser = parse_id)]
    id: u32,
    /// CAN id of the echoes, a standard id 0–0x7FF
    #[arg(long, value_name = "ID", default_value = "0x181", value_parser = parse_id)]
    reply_id: u32,
    /// Frames per write (send) [frames], 1–1000
    #[arg(long, value_name = "B", default_value_t = 1,
          allow_hyphen_values = true, value_parser = number("--batch", 1usize, 1000, false, "frames"))]
    batch: usize,
    /// Pause between batches (send) [µs]
    #[arg(long, value_name = "US", default_value_t = 0,
          allow_hyphen_values = true, value_parser = number("--interval-us", 0u64, 60_000_000, false, "µs"))]
    interval_us: u64,
    /// Give up after this long [s], 1–86400
    #[arg(long = "timeout-s", value_name = "S", default_value_t = 20,
          allow_hyphen_values = true, value_parser = number("--timeout-s", 1u64, 86_400, false, "s"))]
    timeout_s: u64,
    /// ping: write the raw round-trip samples here, one µs value a line
    #[arg(long, value_name = "FILE")]
    samples: Option<String>,
    /// `-v`/`-q`.
    #[command(flatten)]
    verbosity: Verbosity,
}

fn parse_id(s: &str) -> Result<u32, String> {
    let v = s.strip_prefix("0x").map_or_else(
        || s.parse::<u32>().ok(),
        |h| u32::from_str_radix(h, 16).ok(),
    );
    v.filter(|v| *v <= 0x7FF)
        .ok_or_else(|| format!("id {s:?}: a standard id 0..0x7FF"))
}

fn seq_of(f: &Frame) -> Option<u32> {
    (f.len >= 4).then(|| u32::from_le_bytes([f.data[0], f.data[1], f.data[2], f.data[3]]))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let a = match cli::parse::<Args>(&args) {
        Ok(a) => a,
        Err(e) => std::process::exit(cli::exit_code(&e)),
    };
    cli::init_logging(a.verbosity);
    let mut bus = match open(&a.bus) {
        Ok(b) => b,
        Err(e) => {
            tracing::error!("{e}");
            std::process::exit(1);
        }
    };
    // Tell the test harness we are on the bus (it starts sending only after this line).
    println!("peer: ready on {}", a.bus);
    let code = match a.mode {
        Mode::Echo | Mode::Recv => receive(&mut *bus, &a, a.mode == Mode::Echo),
        Mode::Send => send(&mut *bus, &a),
        Mode::Ping => ping(&mut *bus, &a),
    };
    std::process::exit(code);
}

fn receive(bus: &mut (dyn CanBus + Send), a: &Args, echo: bool) -> i32 {
    let mut expected: u32 = 0;
    let mut errors = 0u64;
    let mut got = 0u64;
    let mut replies: Vec<Frame> = Vec::with_capacity(256);
    let deadline = Instant::now() + Duration::from_secs(a.timeout_s);
    while got < a.count {
        let first = match bus.recv_deadline(deadline) {
            Ok(Some(f)) => f,
            Ok(None) => {
                println!(
                    "peer: timeout after {got} of {} frames, {errors} out of order",
                    a.count
                );
                return 1;
            }
            Err(e) => {
                println!("peer: error after {got} frames: {e}");
                return 1;
            }
        };
        // Take everything already queued too, so the echo of one read goes out in one write.
        let mut batch = vec![first];
        while let Ok(Some(f)) = bus.try_recv() {
            batch.push(f);
        }
        replies.clear();
        for f in batch {
            got += 1;
            if seq_of(&f) != Some(expected) {
                errors += 1;
                if errors <= 5 {
                    tracing::warn!(
                        "frame {got}: sequence {:?}, expected {expected}",
                        seq_of(&f)
                    );
                }
            }
            expected = seq_of(&f).unwrap_or(expected).wrapping_add(1);
            if echo {
                let mut r = f;
                r.id = a.reply_id;
                r.timestamp_us = 0;
                replies.push(r);
            }
        }
        if echo {
            if let Err(e) = bus.send_batch(&replies) {
                println!("peer: echo failed after {got} frames: {e}");
                return 1;
            }
        }
    }
    let s = bus.stats();
    println!(
        "peer: {} {got} frames, {errors} out of order or lost; {} frames sent in {} writes",
        if echo { "echoed" } else { "received" },
        s.tx_frames,
        s.tx_writes
    );
    i32::from(errors != 0)
}

fn send(bus: &mut (dyn CanBus + Send), a: &Args) -> i32 {
    let mut seq: u32 = 0;
    let mut batch = Vec::with_capacity(a.batch);
    while u64::from(seq) < a.count {
        batch.clear();
        while batch.len() < a.batch && u64::from(seq) < a.count {
            let b = seq.to_le_bytes();
            batch.push(
                Frame::new(a.id, &[b[0], b[1], b[2], b[3], 0xA5, 0x5A, 0, 0xFF]).expect("valid id"),
            );
            seq += 1;
        }
        if let Err(e) = bus.send_batch(&batch) {
            println!("peer: send failed at frame {seq}: {e}");
            return 1;
        }
        if a.interval_us > 0 {
            std::thread::sleep(Duration::from_micros(a.interval_us));
        }
    }
    // Let the last frames leave before the socket closes.
    if !matches!(bus.flush(Duration::from_secs(5)), Ok(true)) {
        println!("peer: could not flush the last frames");
        return 1;
    }
    let s = bus.stats();
    println!(
        "peer: sent {} frames in {} writes",
        s.tx_frames, s.tx_writes
    );
    0
}

fn ping(bus: &mut (dyn CanBus + Send), a: &Args) -> i32 {
    // The hub holds frames for a client for its join delay (20 ms) after the handshake; the
    // first echo would measure that, not the bus.
    std::thread::sleep(Duration::from_millis(50));
    let mut rtt_us: Vec<f64> = Vec::with_capacity(a.count as usize);
    let deadline = Instant::now() + Duration::from_secs(a.timeout_s);
    for k in 0..a.count as u32 {
        let b = k.to_le_bytes();
        let f = Frame::new(a.id, &[b[0], b[1], b[2], b[3], 0, 0, 0, 0]).expect("valid id");
        let t0 = Instant::now();
        if let Err(e) = bus.send(&f) {
            println!("peer: ping {k}: send failed: {e}");
            return 1;
        }
        match bus.recv_deadline(deadline) {
            Ok(Some(r)) if r.id == a.reply_id && seq_of(&r) == Some(k) => {}
            Ok(Some(r)) => {
                println!(
                    "peer: ping {k}: unexpected frame id 0x{:X} seq {:?} (lost or reordered)",
                    r.id,
                    seq_of(&r)
                );
                return 1;
            }
            Ok(None) => {
                println!("peer: ping {k}: no echo before the timeout");
                return 1;
            }
            Err(e) => {
                println!("peer: ping {k}: {e}");
                return 1;
            }
        }
        rtt_us.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    if let Some(path) = &a.samples {
        let text: String = rtt_us.iter().map(|v| format!("{v:.1}\n")).collect();
        if let Err(e) = std::fs::write(path, text) {
            println!("peer: --samples {path}: {e}");
            return 1;
        }
    }
    let mut sorted = rtt_us.clone();
    sorted.sort_by(f64::total_cmp);
    let q = |p: f64| {
        sorted
            .get(((sorted.len() as f64 - 1.0) * p).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    println!(
        "peer: ping {} round trips, none lost or reordered; rtt_us median {:.1} p99 {:.1} max {:.1}",
        rtt_us.len(),
        q(0.5),
        q(0.99),
        q(1.0)
    );
    0
}
