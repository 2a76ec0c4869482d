//! The `socketcand://` client against a scripted server: byte-exact handshake, one write per
//! batch, received frames and error reports, refusals.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::thread;
use std::time::Duration;

use uwml_can::{open, BusError, BusErrorKind, CanBus, Frame, SocketcandBus};

fn read_exact_str(s: &mut TcpStream, want: &[u8]) {
    let mut got = vec![0u8; want.len()];
    s.read_exact(&mut got).unwrap();
    assert_eq!(String::from_utf8_lossy(&got), String::from_utf8_lossy(want));
}

/// Accept one client and run the handshake byte for byte; hand the socket to `then`.
fn server<F: FnOnce(TcpStream) + Send + 'static>(then: F) -> (u16, thread::JoinHandle<()>) {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    let h = thread::spawn(move || {
        let (mut s, _) = l.accept().unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s.set_nodelay(true).unwrap();
        s.write_all(b"< hi >").unwrap();
        read_exact_str(&mut s, b"< open vcan0 >");
        s.write_all(b"< ok >").unwrap();
        read_exact_str(&mut s, b"< rawmode >");
        s.write_all(b"< ok >").unwrap();
        then(s);
    });
    (port, h)
}

fn connect(port: u16) -> SocketcandBus {
    let uri = format!("socketcand://127.0.0.1:{port}/vcan0");
    SocketcandBus::connect("127.0.0.1", port, "vcan0", &uri).unwrap()
}

#[test]
fn handshake_and_one_write_per_batch() {
    let (port, h) = server(|mut s| {
        // The whole batch arrives in one segment: a single read returns all of it.
        let want: &[u8] =
            b"< send 080 0 >< send 201 4 0F 00 64 00 >< send 1ABCDEF0 8 01 02 03 04 05 06 07 08 >";
        let mut buf = [0u8; 1024];
        let n = s.read(&mut buf).unwrap();
        assert_eq!(
            String::from_utf8_lossy(&buf[..n]),
            String::from_utf8_lossy(want)
        );
        // Frames from the server, one of them split across two writes.
        s.write_all(b"< frame 181 10.000001 0102 >< frame 0000001F 10.5 ")
            .unwrap();
        thread::sleep(Duration::from_millis(20));
        s.write_all(b"AABB >< echo >< frame 080 11.000000  >")
            .unwrap();
        thread::sleep(Duration::from_millis(200));
    });
    let mut bus = connect(port);
    bus.send_batch(&[
        Frame::new(0x080, &[]).unwrap(),
        Frame::new(0x201, &[0x0F, 0x00, 0x64, 0x00]).unwrap(),
        Frame::new_extended(0x1ABC_DEF0, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap(),
    ])
    .unwrap();
    let a = bus.recv_timeout(Duration::from_secs(5)).unwrap().unwrap();
    assert_eq!(
        (a.id, a.extended, a.payload()),
        (0x181, false, &[1u8, 2][..])
    );
    assert_eq!(bus.last_server_timestamp_us(), 10_000_001);
    let b = bus.recv_timeout(Duration::from_secs(5)).unwrap().unwrap();
    assert_eq!(
        (b.id, b.extended, b.payload()),
        (0x1F, true, &[0xAAu8, 0xBB][..])
    );
    assert_eq!(bus.last_server_timestamp_us(), 10_500_000);
    let c = bus.recv_timeout(Duration::from_secs(5)).unwrap().unwrap();
    assert_eq!((c.id, c.len), (0x080, 0));
    // Local receive stamps on the monotonic clock, in order.
    assert!(a.timestamp_us <= b.timestamp_us && b.timestamp_us <= c.timestamp_us);
    assert!(c.timestamp_us <= bus.now_us());
    assert_eq!(bus.recv_timeout(Duration::from_millis(10)).unwrap(), None);
    let st = bus.stats();
    assert_eq!((st.tx_frames, st.rx_frames), (3, 3));
    assert_eq!(bus.protocol_errors(), 0);
    h.join().unwrap();
}

#[test]
fn error_frames_from_the_server_are_typed() {
    let (port, h) = server(|mut s| {
        // socketcand forwards SocketCAN error frames as `< error CANID SEC.USEC >`.
        s.write_all(b"< error 20000040 1.000000 >< error 20000004 1.000001 >< error bad command >< frame 123 1.0 01 >").unwrap();
        thread::sleep(Duration::from_millis(200));
    });
    let mut bus = connect(port);
    let kinds: Vec<BusErrorKind> = (0..2)
        .map(|_| bus.recv_timeout(Duration::from_secs(5)).unwrap_err().kind())
        .collect();
    assert_eq!(kinds, [BusErrorKind::BusOff, BusErrorKind::ControllerError]);
    // A complaint that is not an error frame is counted and skipped; the stream goes on.
    let f = bus.recv_timeout(Duration::from_secs(5)).unwrap().unwrap();
    assert_eq!(f.id, 0x123);
    assert_eq!(bus.protocol_errors(), 1);
    assert_eq!(bus.stats().error_frames, 2);
    h.join().unwrap();
}

#[test]
fn refused_open_and_wrong_greeting_are_protocol_errors() {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    let h = thread::spawn(move || {
        let (mut s, _) = l.accept().unwrap();
        s.write_all(b"< hi >").unwrap();
        let mut buf = [0u8; 64];
        let _ = s.read(&mut buf).unwrap();
        s.write_all(b"< error no such bus >").unwrap();
        let (mut s2, _) = l.accept().unwrap();
        s2.write_all(b"HTTP/1.1 400 Bad Request\r\n\r\n").unwrap();
        thread::sleep(Duration::from_millis(200));
    });
    let uri = format!("socketcand://127.0.0.1:{port}/vcan0");
    let e = open(&uri).err().unwrap();
    assert_eq!(e.kind(), BusErrorKind::Protocol, "{e}");
    assert!(e.to_string().contains("no such bus"), "{e}");
    let e = open(&uri).err().unwrap();
    assert!(
        matches!(e, BusError::Protocol(_) | BusError::Disconnected(_)),
        "{e}"
    );
    h.join().unwrap();
}

#[test]
fn remote_and_invalid_frames_are_refused_before_writing() {
    let (port, h) = server(|mut s| {
        s.set_read_timeout(Some(Duration::from_millis(300)))
            .unwrap();
        let mut buf = [0u8; 256];
        // Only the valid frame after the refusals arrives.
        let n = s.read(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"< send 7FF 1 FF >");
    });
    let mut bus = connect(port);
    let rtr = Frame {
        rtr: true,
        ..Frame::new(0x701, &[]).unwrap()
    };
    assert_eq!(
        bus.send(&rtr).unwrap_err().kind(),
        BusErrorKind::Unsupported
    );
    let bad = Frame {
        id: 0x800,
        ..Frame::new(0x7FF, &[]).unwrap()
    };
    assert_eq!(
        bus.send_batch(&[Frame::new(0x100, &[]).unwrap(), bad])
            .unwrap_err()
            .kind(),
        BusErrorKind::InvalidFrame
    );
    bus.send(&Frame::new(0x7FF, &[0xFF]).unwrap()).unwrap();
    assert!(bus.flush(Duration::from_secs(1)).unwrap());
    h.join().unwrap();
}

#[test]
fn a_server_that_stops_reading_gives_buffer_full_not_a_hang() {
    let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
    let (port, h) = server(move |s| {
        // Never read; keep the socket open until the client is done (bounded).
        let _ = done_rx.recv_timeout(Duration::from_secs(30));
        drop(s);
    });
    let mut bus = connect(port);
    let batch: Vec<Frame> = (0..100)
        .map(|i| Frame::new(0x200 + (i % 8), &[0xAB; 8]).unwrap())
        .collect();
    let t0 = std::time::Instant::now();
    let mut full = None;
    for _ in 0..100_000 {
        match bus.send_batch(&batch) {
            Ok(()) => {}
            Err(e) => {
                full = Some(e);
                break;
            }
        }
    }
    let e = full.expect("the socket buffers filled up");
    assert_eq!(e.kind(), BusErrorKind::BufferFull, "{e}");
    // Generous bound: filling the loopback buffers takes milliseconds; a blocking send hangs.
    assert!(
        t0.elapsed() < Duration::from_secs(20),
        "send blocked for {:?}",
        t0.elapsed()
    );
    let st = bus.stats();
    assert!(st.tx_retries >= 5 && st.tx_buffer_full == 1, "{st:?}");
    // Drop must not hang either (bounded flush).
    let t1 = std::time::Instant::now();
    drop(bus);
    assert!(t1.elapsed() < Duration::from_secs(10));
    done_tx.send(()).unwrap();
    h.join().unwrap();
}

/// The batched path under back-pressure: a server that reads nothing for a while makes the
/// client's writes partial and then refused (`BufferFull`); once it reads, every frame of every
/// accepted batch arrives complete (each message parses), in order, none lost, none duplicated —
/// and nothing of a refused batch.
#[test]
fn batches_survive_partial_writes_complete_in_order_and_without_loss() {
    use uwml_can::socketcand::{Message, Parser};
    let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
    let (res_tx, res_rx) = std::sync::mpsc::channel::<Vec<Frame>>();
    let (port, h) = server(move |mut s| {
        // Hold off reading until the client's buffers are full.
        let _ = go_rx.recv_timeout(Duration::from_secs(60));
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        let mut p = Parser::new();
        let mut frames = Vec::new();
        let mut buf = vec![0u8; 4096];
        loop {
            let n = s.read(&mut buf).unwrap();
            if n == 0 {
                break; // the client closed after flushing
            }
            p.push(&buf[..n]);
            while let Some(m) = p.next_message() {
                match m {
                    Ok(Message::Send(f)) => frames.push(f),
                    other => panic!("not a whole < send > message: {other:?}"),
                }
            }
        }
        assert_eq!(p.buffered(), 0, "a message was cut at the end");
        res_tx.send(frames).unwrap();
    });
    let mut bus = connect(port);
    // Three frames per batch, as a cycle's RPDOs: ids 0x201–0x203, payload = batch number.
    let batch = |k: u32| -> [Frame; 3] {
        [0x201, 0x202, 0x203].map(|id| Frame::new(id, &k.to_le_bytes()).unwrap())
    };
    let mut accepted = 0u32;
    let mut refused = None;
    for k in 0..1_000_000u32 {
        match bus.send_batch(&batch(k)) {
            Ok(()) => accepted += 1,
            Err(e) => {
                refused = Some((k, e));
                break;
            }
        }
    }
    let (k_refused, e) = refused.expect("the unread socket filled up");
    assert_eq!(e.kind(), BusErrorKind::BufferFull, "{e}");
    assert_eq!(k_refused, accepted);
    go_tx.send(()).unwrap();
    assert!(
        bus.flush(Duration::from_secs(20)).unwrap(),
        "queued bytes did not drain"
    );
    let st = bus.stats();
    assert_eq!(st.tx_frames, 3 * u64::from(accepted));
    // The refusal came after the bounded retries, i.e. bytes were queued behind partial writes.
    assert!(st.tx_retries >= 5 && st.tx_buffer_full == 1, "{st:?}");
    drop(bus);
    h.join().unwrap();
    let got = res_rx.recv().unwrap();
    assert_eq!(
        got.len(),
        3 * accepted as usize,
        "frames lost or duplicated"
    );
    for (i, f) in got.iter().enumerate() {
        let want = &batch(i as u32 / 3)[i % 3];
        assert_eq!(
            (f.id, f.payload()),
            (want.id, want.payload()),
            "frame {i} out of order"
        );
    }
}
