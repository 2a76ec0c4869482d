//! The hub over real loopback TCP: byte-exact handshake and frames, the join delay, ordering and
//! no echo with several clients, channels, the candump log, bus-load accounting, refusals.
//! Correctness only, no timing asserts beyond generous upper bounds on waits.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::os::unix::net::UnixStream;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use uwml_can::{CanBus, Frame, SocketcandBus};
use uwml_vcan::hub::{Hub, HubConfig, HubStats};

struct Running {
    addr: SocketAddr,
    stop: UnixStream,
    handle: JoinHandle<HubStats>,
}

fn start(mut cfg: HubConfig) -> Running {
    cfg.port = 0;
    cfg.quiet = true;
    let mut hub = Hub::bind(cfg).expect("bind");
    let addr = hub.local_addr();
    let (rx, tx) = UnixStream::pair().unwrap();
    let handle = std::thread::spawn(move || hub.run(Some(&rx)).expect("hub run"));
    Running {
        addr,
        stop: tx,
        handle,
    }
}

impl Running {
    fn stop(mut self) -> HubStats {
        self.stop.write_all(b"x").unwrap();
        self.handle.join().unwrap()
    }
    fn client(&self, channel: &str) -> SocketcandBus {
        let uri = format!("socketcand://{}/{channel}", self.addr);
        SocketcandBus::connect("127.0.0.1", self.addr.port(), channel, &uri).expect("connect")
    }
}

/// Read exactly what one `read` returns (up to 4 KiB), waiting up to 5 s.
fn read_once(s: &mut TcpStream) -> Vec<u8> {
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = [0u8; 4096];
    let n = s.read(&mut buf).expect("read");
    buf[..n].to_vec()
}

fn read_until(s: &mut TcpStream, want_len: usize) -> Vec<u8> {
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    while out.len() < want_len {
        let n = s.read(&mut buf).expect("read");
        assert!(n > 0, "closed");
        out.extend_from_slice(&buf[..n]);
    }
    out
}

fn raw_join(addr: SocketAddr, channel: &str) -> TcpStream {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_nodelay(true).unwrap();
    assert_eq!(read_once(&mut s), b"< hi >", "< hi > must arrive alone");
    s.write_all(format!("< open {channel} >").as_bytes())
        .unwrap();
    assert_eq!(read_once(&mut s), b"< ok >");
    s.write_all(b"< rawmode >").unwrap();
    assert_eq!(read_once(&mut s), b"< ok >");
    s
}

#[test]
fn byte_exact_handshake_and_frames_with_join_delay() {
    let hub = start(HubConfig::default());
    let mut a = raw_join(hub.addr, "vcan0");
    let mut b = TcpStream::connect(hub.addr).unwrap();
    b.set_nodelay(true).unwrap();
    assert_eq!(read_once(&mut b), b"< hi >");
    b.write_all(b"< open vcan0 >").unwrap();
    assert_eq!(read_once(&mut b), b"< ok >");
    let t_ok = Instant::now();
    b.write_all(b"< rawmode >").unwrap();
    // The < ok > comes alone; A sends as soon as B has it, and the hub must hold those frames
    // for the join delay (20 ms after the < ok >) and then deliver them in one write.
    assert_eq!(read_once(&mut b), b"< ok >", "< ok > must come alone");
    a.write_all(b"< send 205 4 f 0 64 0 >< send 080 0  >< send 1ABCDEF0 2 aa 5 >")
        .unwrap();
    let got = read_until(&mut b, 1);
    let waited = t_ok.elapsed();
    assert!(
        waited >= Duration::from_millis(15),
        "frames came {waited:?} after < ok >, before the join delay"
    );
    let text = String::from_utf8(got).unwrap();
    // `< frame 205 SEC.USEC 0F006400 >< frame 080 SEC.USEC  >< frame 1ABCDEF0 SEC.USEC AA05 >`, in one write.
    let parts: Vec<&str> = text.split("><").collect();
    assert_eq!(parts.len(), 3, "{text:?}");
    let check = |p: &str, id: &str, data: &str| {
        let p = p.trim_start_matches('<').trim_end_matches('>');
        let w: Vec<&str> = p.split(' ').collect();
        // ["", "frame", ID, TS, DATA, ""] — DATA empty for an empty frame (two spaces).
        assert_eq!(w.len(), 6, "{p:?}");
        assert_eq!(
            (w[0], w[1], w[2], w[4], w[5]),
            ("", "frame", id, data, ""),
            "{p:?}"
        );
        let (sec, usec) = w[3].split_once('.').unwrap();
        assert!(
            sec.parse::<u64>().unwrap() > 1_600_000_000,
            "wall-clock seconds: {sec}"
        );
        assert_eq!(usec.len(), 6);
    };
    check(parts[0], "205", "0F006400");
    check(parts[1], "080", "");
    check(parts[2], "1ABCDEF0", "AA05");
    assert!(
        text.contains("< frame 080 ") && text.contains("  >< frame 1ABCDEF0"),
        "{text:?}"
    );
    // No echo to the sender; echo command answered.
    a.write_all(b"< echo >").unwrap();
    assert_eq!(read_once(&mut a), b"< echo >");
    drop((a, b));
    let s = hub.stop();
    assert_eq!(s.frames_in, 3);
    assert_eq!(s.frames_out, 3);
    assert_eq!(s.parse_errors, 0);
}

#[test]
fn three_clients_total_order_and_no_echo() {
    let hub = start(HubConfig::default());
    const N: u32 = 3000;
    // A silent observer sees every frame: the bus order. Each sender must see exactly that
    // order minus its own frames.
    let mut observer = hub.client("vcan0");
    let senders: Vec<SocketcandBus> = (0..3).map(|_| hub.client("vcan0")).collect();
    std::thread::sleep(Duration::from_millis(60)); // past every client's join delay
    let handles: Vec<_> = senders
        .into_iter()
        .enumerate()
        .map(|(k, mut bus)| {
            std::thread::spawn(move || {
                let id = 0x181 + k as u32;
                let mut received = Vec::new();
                let mut seq = 0u32;
                let deadline = Instant::now() + Duration::from_secs(30);
                while seq < N || received.len() < 2 * N as usize {
                    if seq < N {
                        let batch: Vec<Frame> = (0..1 + seq % 7)
                            .take_while(|i| seq + i < N)
                            .map(|i| Frame::new(id, &(seq + i).to_le_bytes()).unwrap())
                            .collect();
                        seq += batch.len() as u32;
                        bus.send_batch(&batch).unwrap();
                    }
                    while let Some(f) = bus
                        .recv_deadline(Instant::now() + Duration::from_micros(50))
                        .unwrap()
                    {
                        received.push((f.id, u32::from_le_bytes(f.data[..4].try_into().unwrap())));
                    }
                    assert!(
                        Instant::now() < deadline,
                        "client {k}: {} of {} frames",
                        received.len(),
                        2 * N
                    );
                }
                assert!(bus.flush(Duration::from_secs(5)).unwrap());
                (id, received)
            })
        })
        .collect();
    let mut bus_order = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    while bus_order.len() < 3 * N as usize {
        if let Some(f) = observer.recv_deadline(deadline).unwrap() {
            bus_order.push((f.id, u32::from_le_bytes(f.data[..4].try_into().unwrap())));
        } else {
            panic!("observer: {} of {} frames", bus_order.len(), 3 * N);
        }
    }
    // Each sender's frames appear in its own order.
    for k in 0..3u32 {
        let seqs: Vec<u32> = bus_order
            .iter()
            .filter(|(id, _)| *id == 0x181 + k)
            .map(|(_, s)| *s)
            .collect();
        assert_eq!(
            seqs,
            (0..N).collect::<Vec<_>>(),
            "sender {k} order on the bus"
        );
    }
    for h in handles {
        let (id, received) = h.join().unwrap();
        assert!(
            received.iter().all(|(i, _)| *i != id),
            "client 0x{id:X} got its own frames back"
        );
        let expected: Vec<(u32, u32)> = bus_order
            .iter()
            .copied()
            .filter(|(i, _)| *i != id)
            .collect();
        assert_eq!(received.len(), expected.len());
        assert!(
            received == expected,
            "client 0x{id:X} saw another order than the bus"
        );
    }
    assert_eq!(observer.try_recv().unwrap(), None);
    let s = hub.stop();
    assert_eq!(s.frames_in, 3 * N as u64);
    assert_eq!(s.frames_out, 3 * N as u64 * 3);
}

#[test]
fn channels_are_separate_and_bcm_mode_gets_nothing() {
    let hub = start(HubConfig::default());
    let mut a = hub.client("vcan0");
    let mut b = hub.client("vcan0");
    let mut other = hub.client("vcan1");
    // A client that opened but stayed in broadcast-manager mode.
    let mut bcm = TcpStream::connect(hub.addr).unwrap();
    assert_eq!(read_once(&mut bcm), b"< hi >");
    bcm.write_all(b"< open vcan0 >").unwrap();
    assert_eq!(read_once(&mut bcm), b"< ok >");
    std::thread::sleep(Duration::from_millis(40));
    a.send(&Frame::new(0x123, &[1]).unwrap()).unwrap();
    let f = b
        .recv_timeout(Duration::from_secs(5))
        .unwrap()
        .expect("frame on vcan0");
    assert_eq!((f.id, f.payload()), (0x123, &[1u8][..]));
    assert!(f.timestamp_us > 0);
    assert_eq!(
        other.recv_timeout(Duration::from_millis(100)).unwrap(),
        None
    );
    bcm.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let mut buf = [0u8; 64];
    assert!(bcm.read(&mut buf).is_err(), "a bcm-mode client got data");
    drop((a, b, other, bcm));
    let s = hub.stop();
    let names: Vec<&str> = s.channels.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["vcan0", "vcan1"]);
}

#[test]
fn candump_log_and_bus_load() {
    let dir = std::env::temp_dir().join(format!("uwml_can_hub_log_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("bus.log");
    let hub = start(HubConfig {
        log: Some(log.clone()),
        ..HubConfig::default()
    });
    let mut master = hub.client("vcan0");
    let mut drive = hub.client("vcan0");
    std::thread::sleep(Duration::from_millis(40));
    // 20 cycles of the default layout, one write each: SYNC + 3 × TPDO1 (8 B) + 3 × RPDO1 (4 B)
    // = 745 µs of worst-case bus time per 1 ms cycle; then one overloaded cycle (SYNC + 8 × 8 B).
    for k in 0..20u8 {
        let mut cycle = vec![Frame::new(0x080, &[]).unwrap()];
        for n in 1..=3 {
            cycle.push(Frame::new(0x180 + n, &[k; 8]).unwrap());
        }
        for n in 1..=3 {
            cycle.push(Frame::new(0x200 + n, &[k; 4]).unwrap());
        }
        master.send_batch(&cycle).unwrap();
        for _ in 0..cycle.len() {
            drive
                .recv_timeout(Duration::from_secs(5))
                .unwrap()
                .expect("frame");
        }
    }
    let mut burst = vec![Frame::new(0x080, &[]).unwrap()];
    burst.extend((0..8).map(|n| Frame::new(0x190 + n, &[0xEE; 8]).unwrap()));
    burst.push(Frame::new_extended(0x1234_5678, &[0x01, 0x02]).unwrap());
    master.send_batch(&burst).unwrap();
    for _ in 0..burst.len() {
        drive
            .recv_timeout(Duration::from_secs(5))
            .unwrap()
            .expect("frame");
    }
    // The closing SYNC ends the overloaded cycle.
    master.send(&Frame::new(0x080, &[]).unwrap()).unwrap();
    drive
        .recv_timeout(Duration::from_secs(5))
        .unwrap()
        .expect("frame");
    drop((master, drive));
    let s = hub.stop();
    let (_, load) = &s.channels[0];
    // SYNC + 8 × 135 µs + extended 2 B (100 bits) = 1235 µs in the burst cycle.
    assert!((load.cyclic_worst - 1.235).abs() < 1e-9, "{load:?}");
    assert_eq!(load.overloaded_cycles, 1, "{load:?}");
    assert_eq!(load.frames, 20 * 7 + 10 + 1);
    assert!(load.window_worst > 0.0 && load.mean > 0.0);

    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 20 * 7 + 10 + 1);
    let body = |l: &str| l.split_once(") ").unwrap().1.to_string();
    assert_eq!(body(lines[0]), "vcan0 080#");
    assert_eq!(body(lines[1]), "vcan0 181#0000000000000000");
    assert_eq!(body(lines[4]), "vcan0 201#00000000");
    assert_eq!(body(lines[20 * 7 + 9]), "vcan0 12345678#0102");
    let ts = lines[0]
        .strip_prefix('(')
        .unwrap()
        .split_once(')')
        .unwrap()
        .0;
    let (sec, usec) = ts.split_once('.').unwrap();
    assert!(sec.parse::<u64>().unwrap() > 1_600_000_000);
    assert_eq!(usec.len(), 6);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn refuses_non_loopback_and_bad_arguments() {
    let cfg = HubConfig {
        host: "0.0.0.0".into(),
        port: 0,
        ..HubConfig::default()
    };
    let e = Hub::bind(cfg)
        .err()
        .expect("non-loopback bind must be refused");
    assert!(
        e.contains("--allow-non-loopback") && e.contains("0.0.0.0"),
        "{e}"
    );
    let args = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    for (bad, field) in [
        (&["--port", "70000"][..], "--port"),
        (&["--bitrate", "0"][..], "--bitrate"),
        (&["--cycle-us", "x"][..], "--cycle-us"),
        (&["--cycle-clock", "tai"][..], "--cycle-clock"),
        (&["--duration", "0"][..], "--duration"),
        (&["--frobnicate"][..], "--frobnicate"),
    ] {
        let e = HubConfig::from_args(&args(bad)).unwrap_err();
        assert!(e.contains(field), "{e}");
    }
    assert!(HubConfig::from_args(&args(&["--help"])).unwrap().is_none());
    let c = HubConfig::from_args(&args(&[
        "--port",
        "0",
        "--window-ms",
        "10",
        "--cycle-clock",
        "wall",
    ]))
    .unwrap()
    .unwrap();
    assert_eq!((c.port, c.window_us), (0, 10_000));
    assert_eq!(uwml_vcan::hub::cli_main(&args(&["--port", "99999"])), 2);
}

#[test]
fn garbage_from_a_client_does_not_hurt_others() {
    let hub = start(HubConfig::default());
    let mut a = raw_join(hub.addr, "vcan0");
    let mut b = hub.client("vcan0");
    std::thread::sleep(Duration::from_millis(40));
    a.write_all(b"junk< send 800 0 >< send 12 9 >< frobnicate >< send 7FF 1 ff >")
        .unwrap();
    let f = b
        .recv_timeout(Duration::from_secs(5))
        .unwrap()
        .expect("the valid frame");
    assert_eq!((f.id, f.payload()), (0x7FF, &[0xFFu8][..]));
    let reply = String::from_utf8(read_once(&mut a)).unwrap();
    assert!(
        reply.contains("< error unsupported command frobnicate"),
        "{reply:?}"
    );
    let mut c = hub.client("vcan0");
    std::thread::sleep(Duration::from_millis(40));
    b.send(&Frame::new(0x100, &[]).unwrap()).unwrap();
    assert_eq!(
        c.recv_timeout(Duration::from_secs(5)).unwrap().unwrap().id,
        0x100
    );
    drop((a, b, c));
    let s = hub.stop();
    assert_eq!(s.parse_errors, 3);
}

#[test]
fn socketcand_client_reports_a_dead_server() {
    let hub = start(HubConfig::default());
    let mut a = hub.client("vcan0");
    let _stats = hub.stop();
    let e = loop {
        match a.recv_timeout(Duration::from_secs(5)) {
            Err(e) => break e,
            Ok(None) => panic!("no disconnect seen"),
            Ok(Some(_)) => {}
        }
    };
    assert_eq!(e.kind(), uwml_can::BusErrorKind::Disconnected);
    assert!(e.is_fatal());
    // The URI constructor reaches the same client.
    let e = uwml_can::open("socketcand://127.0.0.1:1/vcan0")
        .err()
        .unwrap();
    assert_eq!(e.kind(), uwml_can::BusErrorKind::Disconnected, "{e}");
}

/// The leg's cycle at 1 kHz with five clients: a master (SYNC, then 3 RPDOs once the 3 TPDOs of
/// that SYNC arrived), three drives (TPDO1 on SYNC), and a silent logger. Lock-step by causality:
/// the master waits for frames, so every check is exact; the pacing is real time (one SYNC per
/// ms), and the measured SYNC → last TPDO latency is printed, not asserted.
#[test]
fn five_clients_at_1khz_default_layout() {
    const CYCLES: u32 = 500;
    let hub = start(HubConfig::default());
    let mut master = hub.client("vcan0");
    let mut logger = hub.client("vcan0");
    let drives: Vec<SocketcandBus> = (0..3).map(|_| hub.client("vcan0")).collect();
    std::thread::sleep(Duration::from_millis(60));
    let drive_threads: Vec<_> = drives
        .into_iter()
        .enumerate()
        .map(|(n, mut bus)| {
            std::thread::spawn(move || {
                let node = n as u32 + 1;
                let mut k = 0u32;
                let mut rpdos = 0u32;
                let deadline = Instant::now() + Duration::from_secs(30);
                while rpdos < CYCLES {
                    let f = bus
                        .recv_deadline(deadline)
                        .unwrap()
                        .expect("drive: frame before the deadline");
                    match f.id {
                        0x080 => {
                            // TPDO1: position + velocity, 8 bytes, tagged with the cycle.
                            let mut d = [0u8; 8];
                            d[..4].copy_from_slice(&k.to_le_bytes());
                            bus.send(&Frame::new(0x180 + node, &d).unwrap()).unwrap();
                            k += 1;
                        }
                        id if id == 0x200 + node => {
                            // RPDO1 of cycle k−1 arrives after SYNC k−1 and before SYNC k.
                            let c = u32::from_le_bytes(f.data[..4].try_into().unwrap());
                            assert_eq!(c + 1, k, "drive {node}: RPDO of cycle {c} after SYNC {k}");
                            rpdos += 1;
                        }
                        _ => {}
                    }
                }
                assert!(bus.flush(Duration::from_secs(5)).unwrap());
            })
        })
        .collect();
    let mut latency_us = Vec::with_capacity(CYCLES as usize);
    let t0 = Instant::now();
    for k in 0..CYCLES {
        let due = t0 + Duration::from_millis(u64::from(k));
        if let Some(d) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        let sent = Instant::now();
        master.send(&Frame::new(0x080, &[]).unwrap()).unwrap();
        let mut seen = 0;
        while seen < 3 {
            let f = master
                .recv_timeout(Duration::from_secs(5))
                .unwrap()
                .expect("TPDO within 5 s");
            assert!((0x181..=0x183).contains(&f.id), "master got 0x{:X}", f.id);
            assert_eq!(
                u32::from_le_bytes(f.data[..4].try_into().unwrap()),
                k,
                "TPDO of another cycle"
            );
            seen += 1;
        }
        latency_us.push(sent.elapsed().as_secs_f64() * 1e6);
        let rpdos: Vec<Frame> = (1..=3)
            .map(|n| Frame::new(0x200 + n, &k.to_le_bytes()).unwrap())
            .collect();
        master.send_batch(&rpdos).unwrap();
    }
    for t in drive_threads {
        t.join().unwrap();
    }
    // The logger saw the whole bus: per cycle SYNC, 3 TPDOs, 3 RPDOs.
    let mut log = Vec::new();
    while log.len() < CYCLES as usize * 7 {
        log.push(
            logger
                .recv_timeout(Duration::from_secs(5))
                .unwrap()
                .expect("logger frame")
                .id,
        );
    }
    for (k, cyc) in log.chunks(7).enumerate() {
        assert_eq!(cyc[0], 0x080, "cycle {k}");
        let mut t: Vec<u32> = cyc[1..4].to_vec();
        t.sort_unstable();
        assert_eq!(t, [0x181, 0x182, 0x183], "cycle {k}");
        assert_eq!(&cyc[4..], &[0x201, 0x202, 0x203], "cycle {k}");
    }
    drop((master, logger));
    let s = hub.stop();
    let (_, load) = &s.channels[0];
    // SYNC + 3 × 8 B + 3 × 4 B = 745 µs per 1 ms cycle, exactly (docs/canopen.md).
    assert!((load.cyclic_worst - 0.745).abs() < 1e-9, "{load:?}");
    assert_eq!(load.frames, u64::from(CYCLES) * 7);
    latency_us.sort_by(f64::total_cmp);
    let q = |p: f64| latency_us[((latency_us.len() - 1) as f64 * p) as usize];
    println!(
        "1 kHz, 5 clients, {CYCLES} cycles: SYNC → 3rd TPDO median {:.0} µs, p99 {:.0} µs, max {:.0} µs; hub load cyclic_worst {:.1} %, window_worst {:.1} %, mean {:.1} %, {} overloaded cycles",
        q(0.5),
        q(0.99),
        q(1.0),
        load.cyclic_worst * 100.0,
        load.window_worst * 100.0,
        load.mean * 100.0,
        load.overloaded_cycles
    );
}

/// A client that sends a megabyte of seeded random bytes mixed with valid messages: the hub
/// neither panics nor stalls, relays exactly the valid frames that survived intact, and serves
/// the other clients throughout.
#[test]
fn a_megabyte_of_junk_from_one_client() {
    let hub = start(HubConfig::default());
    let mut junk_client = raw_join(hub.addr, "vcan0");
    let mut rx = hub.client("vcan0");
    let mut bystander = hub.client("vcan0");
    std::thread::sleep(Duration::from_millis(40));
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut stream = Vec::with_capacity(1 << 20);
    while stream.len() < 1 << 20 {
        for _ in 0..(next() % 64) {
            // Random bytes, but never '<' or '>' so the valid messages below stay intact.
            let b = next() as u8;
            stream.push(if b == b'<' || b == b'>' { b'x' } else { b });
        }
        // Close any message the random bytes may have opened, then one valid frame.
        stream.extend_from_slice(b">< send 321 2 ab cd >");
    }
    let valid = stream
        .windows(20)
        .filter(|w| w == b"< send 321 2 ab cd >")
        .count();
    junk_client.write_all(&stream).unwrap();
    // Meanwhile the bystander keeps talking.
    bystander.send(&Frame::new(0x123, &[7]).unwrap()).unwrap();
    let mut got_321 = 0usize;
    let mut got_123 = 0usize;
    while got_321 < valid || got_123 < 1 {
        let f = rx
            .recv_timeout(Duration::from_secs(10))
            .unwrap()
            .expect("frames keep flowing");
        match f.id {
            0x321 => {
                assert_eq!(f.payload(), &[0xAB, 0xCD]);
                got_321 += 1
            }
            0x123 => got_123 += 1,
            other => panic!("unexpected frame 0x{other:X}"),
        }
    }
    assert_eq!(rx.recv_timeout(Duration::from_millis(50)).unwrap(), None);
    drop((junk_client, rx, bystander));
    let s = hub.stop();
    assert_eq!(s.frames_in as usize, valid + 1);
    assert!(s.parse_errors > 0);
}

/// `--unix PATH`: the same protocol over a Unix-domain socket, byte for byte, and one bus with the
/// TCP clients — frames relayed both ways, in order, no echo; the socket file goes with the hub.
#[test]
fn unix_socket_clients_share_the_bus_with_tcp_clients() {
    let path = std::env::temp_dir().join(format!("uwml-hub-test-{}.sock", std::process::id()));
    // A stale socket file (its listener gone) does not stop the hub.
    drop(std::os::unix::net::UnixListener::bind(&path).unwrap());
    assert!(path.exists());
    let hub = start(HubConfig {
        unix: Some(path.clone()),
        join_delay: Duration::from_millis(0),
        ..HubConfig::default()
    });
    // Byte-exact handshake over the Unix socket.
    let mut raw = UnixStream::connect(&path).unwrap();
    raw.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = [0u8; 256];
    let n = raw.read(&mut buf).unwrap();
    assert_eq!(&buf[..n], b"< hi >");
    raw.write_all(b"< open vcan0 >").unwrap();
    let n = raw.read(&mut buf).unwrap();
    assert_eq!(&buf[..n], b"< ok >");
    raw.write_all(b"< rawmode >").unwrap();
    let n = raw.read(&mut buf).unwrap();
    assert_eq!(&buf[..n], b"< ok >");
    drop(raw);
    // A second hub on a live hub's socket is refused (the first keeps it).
    let e = Hub::bind(HubConfig {
        port: 0,
        unix: Some(path.clone()),
        ..HubConfig::default()
    })
    .err()
    .expect("second hub refused");
    assert!(e.contains("another hub is listening"), "{e}");
    assert!(path.exists());
    // A Rust client through the URI, and a TCP client.
    let uri = format!("socketcand://{}/vcan0", path.display());
    let mut u = uwml_can::open(&uri).expect("open the unix URI");
    let mut t = hub.client("vcan0");
    std::thread::sleep(Duration::from_millis(50));
    let batch: Vec<Frame> = (0..50u8)
        .map(|i| Frame::new(0x200 + u32::from(i), &[i]).unwrap())
        .collect();
    u.send_batch(&batch).unwrap();
    for f in &batch {
        let g = t
            .recv_timeout(Duration::from_secs(5))
            .unwrap()
            .expect("relayed to TCP");
        assert_eq!((g.id, g.payload()), (f.id, f.payload()));
    }
    t.send(&Frame::new(0x181, &[7, 8]).unwrap()).unwrap();
    let g = u
        .recv_timeout(Duration::from_secs(5))
        .unwrap()
        .expect("relayed to unix");
    assert_eq!((g.id, g.payload()), (0x181, &[7u8, 8][..]));
    // No echo of its own frames to the unix client.
    assert!(u.recv_timeout(Duration::from_millis(50)).unwrap().is_none());
    drop(u);
    drop(t);
    let st = hub.stop();
    assert_eq!(st.frames_in, 51);
    assert!(!path.exists(), "socket file left behind");
    // A path that is not absolute is refused with its rule.
    let e = HubConfig::from_args(&["--unix".to_string(), "rel.sock".to_string()]).unwrap_err();
    assert!(e.contains("absolute socket path of 2–107 bytes"), "{e}");
}

/// Values that parse but are not numbers in range (NaN, inf) are errors, not a panic in
/// `Duration::from_secs_f64`; an integer out of range says its range, not "not a number".
#[test]
fn nan_and_out_of_range_arguments_are_named_errors() {
    let args = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    for v in ["nan", "NaN", "inf", "-inf", "1e400"] {
        let e = HubConfig::from_args(&args(&["--duration", v])).unwrap_err();
        assert!(e.contains("--duration") && e.contains(" s"), "{v}: {e}");
    }
    assert_eq!(uwml_vcan::hub::cli_main(&args(&["--duration", "nan"])), 2);
    let e = HubConfig::from_args(&args(&["--port", "70000"])).unwrap_err();
    assert!(e.contains("70000 is outside 0–65535"), "{e}");
    assert!(!e.contains("not a number"), "{e}");
    let e = HubConfig::from_args(&args(&["--port", "-1"])).unwrap_err();
    assert!(e.contains("outside 0–65535"), "{e}");
    let e = HubConfig::from_args(&args(&["--port", "http"])).unwrap_err();
    assert!(e.contains("not a number"), "{e}");
    // A message, not Rust's debug form of an Option.
    let e = HubConfig::from_args(&args(&["--cycle-clock", "tai"])).unwrap_err();
    assert!(e.contains("\"tai\"") && !e.contains("Some("), "{e}");
}

/// Channels whose last client left and that carried no frame are freed: 3000 clients opening
/// a name each leave nothing in the hub or its stats; a channel with traffic keeps its figures.
#[test]
fn channels_are_freed_when_their_last_client_leaves() {
    let hub = start(HubConfig {
        max_clients: 1024,
        ..HubConfig::default()
    });
    for k in 0..3000 {
        let s = raw_join(hub.addr, &format!("ch{k}"));
        drop(s);
    }
    let mut a = raw_join(hub.addr, "busy");
    a.write_all(b"< send 123 1 ff >").unwrap();
    std::thread::sleep(Duration::from_millis(100));
    drop(a);
    std::thread::sleep(Duration::from_millis(100));
    let s = hub.stop();
    let names: Vec<&str> = s.channels.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, vec!["busy"], "{} channels kept", names.len());
    assert_eq!(s.clients_total, 3001);
}

/// A closed channel keeps its figures but not its last bus-load window: before, every closed
/// channel kept ~16 B per frame of its last 100 ms (≈ 90 kB after a lock-step run), so a
/// long-lived hub grew by that much per run (found by the fault soak, docs/soak.md).
#[test]
fn a_closed_channel_gives_its_window_memory_back() {
    let hub = start(HubConfig::default());
    let burst: Vec<u8> = b"< send 123 1 ff >".repeat(3000);
    for k in 0..3 {
        let mut a = raw_join(hub.addr, &format!("run{k}"));
        // Past the join delay, then a lock-step-like flood inside one window.
        std::thread::sleep(Duration::from_millis(50));
        a.write_all(&burst).unwrap();
        std::thread::sleep(Duration::from_millis(100));
        drop(a);
        // More than one window later, the next client's departure releases it.
        std::thread::sleep(Duration::from_millis(150));
    }
    drop(raw_join(hub.addr, "last"));
    std::thread::sleep(Duration::from_millis(100));
    let s = hub.stop();
    let frames: Vec<(&str, u64)> = s
        .channels
        .iter()
        .map(|(n, r)| (n.as_str(), r.frames))
        .collect();
    assert_eq!(frames, vec![("run0", 3000), ("run1", 3000), ("run2", 3000)]);
    assert!(
        s.window_frames_held < 256,
        "closed channels still hold {} frames of window memory",
        s.window_frames_held
    );
}

/// At MAX_CHANNELS kept channels a new name takes the place of the oldest closed one (its
/// figures folded into one stats entry) instead of being refused: before, a long-lived hub
/// refused every new channel once 1024 names had carried traffic.
#[test]
fn a_new_channel_replaces_the_oldest_closed_one_at_the_limit() {
    let hub = start(HubConfig {
        max_clients: 1024,
        ..HubConfig::default()
    });
    let n = uwml_vcan::hub::MAX_CHANNELS + 30;
    for k in 0..n {
        let mut s = raw_join(hub.addr, &format!("ch{k}"));
        s.write_all(b"< send 123 1 ff >").unwrap();
        // The frame is accounted before the client's departure is seen (one poll round).
        std::thread::sleep(Duration::from_millis(1));
        drop(s);
    }
    std::thread::sleep(Duration::from_millis(100));
    let s = hub.stop();
    assert_eq!(s.channels.len(), uwml_vcan::hub::MAX_CHANNELS + 1);
    let (name, folded) = s.channels.last().unwrap();
    assert_eq!(name, uwml_vcan::hub::FOLDED_CHANNELS);
    let total: u64 = s.channels.iter().map(|(_, r)| r.frames).sum();
    assert_eq!(total, n as u64, "every frame counted once");
    assert!(folded.frames >= 30, "{folded:?}");
    let last = format!("ch{}", n - 1);
    assert!(
        s.channels.iter().any(|(c, _)| *c == last),
        "the newest channel is kept"
    );
}

/// An `open` with a 200-character name gets an error reply that says what is allowed (before,
/// no reply at all: the client waited for `< ok >` forever), and the client may try again.
#[test]
fn an_overlong_channel_name_gets_an_error_reply() {
    let hub = start(HubConfig::default());
    let mut s = TcpStream::connect(hub.addr).unwrap();
    assert_eq!(read_once(&mut s), b"< hi >");
    let long = "x".repeat(200);
    s.write_all(format!("< open {long} >").as_bytes()).unwrap();
    let r = String::from_utf8(read_once(&mut s)).unwrap();
    assert!(r.starts_with("< error ") && r.ends_with(" >"), "{r}");
    assert!(r.contains("1–64"), "{r}");
    s.write_all(b"< open vcan0 >").unwrap();
    assert_eq!(read_once(&mut s), b"< ok >");
    drop(s);
    hub.stop();
}

/// SIGINT 0, 5, 20 and 50 ms after `uwml-vcan` starts: it stops every time (exit 0 with its
/// stats, or, before main ran, the default action). Before, a signal that arrived before the
/// handler (installed after parsing and binding) was lost and the hub ran on.
#[test]
fn sigint_in_the_first_milliseconds_stops_uwml_vcan() {
    use std::os::unix::process::ExitStatusExt;
    for delay_ms in [0u64, 5, 20, 50] {
        let mut child = spawn_cmd(env!("CARGO_BIN_EXE_uwml-vcan"), 0)
            .args(["--port", "0", "--quiet"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let ok = std::process::Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
        let t0 = Instant::now();
        let status = loop {
            if let Some(st) = child.try_wait().unwrap() {
                break st;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "{delay_ms} ms: still running"
            );
            std::thread::sleep(Duration::from_millis(10));
        };
        let mut out = String::new();
        child
            .stdout
            .take()
            .unwrap()
            .read_to_string(&mut out)
            .unwrap();
        if status.signal() != Some(2) {
            assert_eq!(status.code(), Some(0), "{delay_ms} ms");
            assert!(out.contains("uwml vcan stats:"), "{delay_ms} ms: {out}");
        }
    }
}

// The program to start: directly when `ignore_int` is 0 (the default action: a signal before
// main ends the process, nothing moved), else through `sh` with SIGINT ignored, as a shell
// script's `cmd &` starts it: there a signal before the handler is installed is lost, which
// is how the stop of the first ~30–60 ms went missing.
use uwml_can::testkit::spawn_cmd;

/// The deterministic form of the lost early signal: `--log` is a FIFO, so the hub blocks while
/// it opens its log, before serving; SIGINT arrives then (SIGINT ignored by the starting shell,
/// as for `cmd &` in a script). The hub must stop once the open returns, not serve on.
#[test]
fn sigint_while_the_hub_is_still_starting_is_not_lost() {
    let dir = std::env::temp_dir().join(format!("uwml_vcan_fifo_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("log.fifo");
    let _ = std::fs::remove_file(&fifo);
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let mut child = spawn_cmd(env!("CARGO_BIN_EXE_uwml-vcan"), 1)
        .args(["--port", "0", "--quiet", "--log", fifo.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Let it reach the open of the FIFO (it blocks there until a reader comes).
    std::thread::sleep(Duration::from_millis(300));
    assert!(std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let reader = {
        let f = fifo.clone();
        std::thread::spawn(move || {
            let mut r = std::fs::File::open(f).unwrap();
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
        })
    };
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break Some(st);
        }
        if t0.elapsed() > Duration::from_secs(5) {
            break None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    if status.is_none() {
        let _ = child.kill();
        let _ = child.wait();
    }
    reader.join().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        status.and_then(|s| s.code()),
        Some(0),
        "the early SIGINT was lost: the hub served on"
    );
}
