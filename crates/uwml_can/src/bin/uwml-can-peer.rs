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
//! Prints one summary line and exits 0 when every frame arrived in order, 1 otherwise, 2 on
//! bad arguments.

use std::time::{Duration, Instant};

use uwml_can::{open, CanBus, Frame};

struct Args {
    mode: String,
    bus: String,
    count: u64,
    id: u32,
    reply_id: u32,
    batch: usize,
    interval_us: u64,
    timeout: Duration,
    samples: Option<String>,
}

fn parse_id(s: &str) -> Result<u32, String> {
    let v = s.strip_prefix("0x").map_or_else(
        || s.parse::<u32>().ok(),
        |h| u32::from_str_radix(h, 16).ok(),
    );
    v.filter(|v| *v <= 0x7FF)
        .ok_or_else(|| format!("id {s:?}: a standard id 0..0x7FF"))
}

fn parse(args: &[String]) -> Result<Args, String> {
    let mut a = Args {
        mode: args
            .first()
            .cloned()
            .ok_or("mode missing: echo, send or recv")?,
        bus: String::new(),
        count: 0,
        id: 0x201,
        reply_id: 0x181,
        batch: 1,
        interval_us: 0,
        timeout: Duration::from_secs(20),
        samples: None,
    };
    let mut it = args.iter().skip(1);
    while let Some(k) = it.next() {
        let v = it.next().ok_or_else(|| format!("{k}: missing value"))?;
        match k.as_str() {
            "--bus" => a.bus = v.clone(),
            "--count" => {
                a.count = v
                    .parse()
                    .map_err(|_| format!("--count {v:?}: a whole number"))?
            }
            "--id" => a.id = parse_id(v)?,
            "--reply-id" => a.reply_id = parse_id(v)?,
            "--batch" => {
                a.batch = v
                    .parse()
                    .ok()
                    .filter(|b| (1..=1000).contains(b))
                    .ok_or("--batch: 1..1000 frames")?
            }
            "--interval-us" => a.interval_us = v.parse().map_err(|_| "--interval-us: whole µs")?,
            "--timeout-s" => {
                a.timeout =
                    Duration::from_secs(v.parse().map_err(|_| "--timeout-s: whole seconds")?)
            }
            "--samples" => a.samples = Some(v.clone()),
            _ => return Err(format!("unknown argument {k:?}")),
        }
    }
    if a.bus.is_empty() {
        return Err("--bus URI missing".into());
    }
    Ok(a)
}

fn seq_of(f: &Frame) -> Option<u32> {
    (f.len >= 4).then(|| u32::from_le_bytes([f.data[0], f.data[1], f.data[2], f.data[3]]))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let a = match parse(&args) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("uwml-can-peer: {e}");
            std::process::exit(2);
        }
    };
    let mut bus = match open(&a.bus) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("uwml-can-peer: {e}");
            std::process::exit(1);
        }
    };
    // Tell the test harness we are on the bus (it starts sending only after this line).
    println!("peer: ready on {}", a.bus);
    let code = match a.mode.as_str() {
        "echo" | "recv" => receive(&mut *bus, &a, a.mode == "echo"),
        "send" => send(&mut *bus, &a),
        "ping" => ping(&mut *bus, &a),
        m => {
            eprintln!("uwml-can-peer: mode {m:?}: allowed echo, send, recv, ping");
            2
        }
    };
    std::process::exit(code);
}

fn receive(bus: &mut (dyn CanBus + Send), a: &Args, echo: bool) -> i32 {
    let mut expected: u32 = 0;
    let mut errors = 0u64;
    let mut got = 0u64;
    let mut replies: Vec<Frame> = Vec::with_capacity(256);
    let deadline = Instant::now() + a.timeout;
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
                    eprintln!(
                        "peer: frame {got}: sequence {:?}, expected {expected}",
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
    let deadline = Instant::now() + a.timeout;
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
