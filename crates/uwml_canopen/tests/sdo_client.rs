//! Byte-exact SDO conversations of the client against scripted server frames: expedited and
//! segmented both ways, every abort path (server aborts with each CiA 301 code; client aborts
//! for timeout, toggle, bad command, malformed frame, out of memory, length, multiplexer).

use uwml_can::Frame;
use uwml_canopen::cob::NodeId;
use uwml_canopen::sdo::{AbortCode, ABORT_CODES};
use uwml_canopen::sdo_client::{AbortOrigin, Outcome, SdoClient, SdoError, StartError, Step};

const T: u64 = 100_000;

fn node() -> NodeId {
    NodeId::new(5).unwrap()
}

fn resp(data: [u8; 8]) -> Frame {
    Frame::new(0x585, &data).unwrap()
}

fn req(data: [u8; 8]) -> Frame {
    Frame::new(0x605, &data).unwrap()
}

fn abort(index: u16, sub: u8, code: u32) -> Frame {
    let i = index.to_le_bytes();
    let c = code.to_le_bytes();
    req([0x80, i[0], i[1], sub, c[0], c[1], c[2], c[3]])
}

fn failed(index: u16, sub: u8, code: AbortCode, origin: AbortOrigin) -> Option<Outcome> {
    Some(Outcome::Failed(SdoError {
        node: node(),
        index,
        sub,
        code,
        origin,
    }))
}

#[test]
fn expedited_upload() {
    let mut c = SdoClient::new(node());
    let f = c.upload(0x6061, 0, 0, T).unwrap();
    assert_eq!(f, req([0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0]));
    let s = c.on_frame(&resp([0x4F, 0x61, 0x60, 0x00, 0x0A, 0, 0, 0]), 10);
    assert_eq!(
        s,
        Step {
            send: None,
            done: Some(Outcome::Uploaded {
                index: 0x6061,
                sub: 0,
                len: 1
            })
        }
    );
    assert_eq!(c.data(), &[0x0A]);
    assert!(!c.busy());
    // Expedited without size indicated (0x42): all 4 bytes.
    c.upload(0x1000, 0, 0, T).unwrap();
    let s = c.on_frame(&resp([0x42, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00]), 10);
    assert_eq!(
        s.done,
        Some(Outcome::Uploaded {
            index: 0x1000,
            sub: 0,
            len: 4
        })
    );
    assert_eq!(c.data(), &[0x92, 0x01, 0x02, 0x00]);
}

#[test]
fn expedited_download_each_size() {
    let mut c = SdoClient::new(node());
    for (data, cmd) in [
        (&[0x0Au8][..], 0x2F),
        (&[1, 2][..], 0x2B),
        (&[1, 2, 3][..], 0x27),
        (&[0xE8, 0x03, 0, 0][..], 0x23),
    ] {
        let f = c.download(0x1017, 0, data, 0, T).unwrap();
        let mut want = [cmd, 0x17, 0x10, 0x00, 0, 0, 0, 0];
        want[4..4 + data.len()].copy_from_slice(data);
        assert_eq!(f, req(want));
        let s = c.on_frame(&resp([0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0]), 5);
        assert_eq!(
            s,
            Step {
                send: None,
                done: Some(Outcome::Downloaded {
                    index: 0x1017,
                    sub: 0
                })
            }
        );
    }
}

#[test]
fn segmented_upload() {
    let name = b"Elmo Gold Twitter"; // 17 bytes: 7 + 7 + 3
    let mut c = SdoClient::new(node());
    assert_eq!(
        c.upload(0x1008, 0, 0, T).unwrap(),
        req([0x40, 0x08, 0x10, 0, 0, 0, 0, 0])
    );
    let s = c.on_frame(&resp([0x41, 0x08, 0x10, 0x00, 17, 0, 0, 0]), 1);
    assert_eq!(s.send, Some(req([0x60, 0, 0, 0, 0, 0, 0, 0])));
    let mut seg = [0x00u8; 8];
    seg[1..].copy_from_slice(&name[0..7]);
    let s = c.on_frame(&resp(seg), 2);
    assert_eq!(s.send, Some(req([0x70, 0, 0, 0, 0, 0, 0, 0])));
    seg[0] = 0x10;
    seg[1..].copy_from_slice(&name[7..14]);
    let s = c.on_frame(&resp(seg), 3);
    assert_eq!(s.send, Some(req([0x60, 0, 0, 0, 0, 0, 0, 0])));
    // Last: t = 0, n = 4 unused, c = 1 → 0x09.
    let s = c.on_frame(&resp([0x09, name[14], name[15], name[16], 0, 0, 0, 0]), 4);
    assert_eq!(
        s,
        Step {
            send: None,
            done: Some(Outcome::Uploaded {
                index: 0x1008,
                sub: 0,
                len: 17
            })
        }
    );
    assert_eq!(c.data(), name);
}

#[test]
fn segmented_download() {
    let data = b"0123456789"; // 10 bytes: 7 + 3
    let mut c = SdoClient::new(node());
    let f = c.download(0x2000, 1, data, 0, T).unwrap();
    assert_eq!(f, req([0x21, 0x00, 0x20, 0x01, 10, 0, 0, 0]));
    let s = c.on_frame(&resp([0x60, 0x00, 0x20, 0x01, 0, 0, 0, 0]), 1);
    assert_eq!(
        s.send,
        Some(req([0x00, b'0', b'1', b'2', b'3', b'4', b'5', b'6']))
    );
    let s = c.on_frame(&resp([0x20, 0, 0, 0, 0, 0, 0, 0]), 2);
    // t = 1, n = 4, c = 1 → 0x19.
    assert_eq!(s.send, Some(req([0x19, b'7', b'8', b'9', 0, 0, 0, 0])));
    let s = c.on_frame(&resp([0x30, 0, 0, 0, 0, 0, 0, 0]), 3);
    assert_eq!(
        s,
        Step {
            send: None,
            done: Some(Outcome::Downloaded {
                index: 0x2000,
                sub: 1
            })
        }
    );
    // Exactly 7 bytes forced segmented: one segment with c = 1 and n = 0 → 0x01.
    let f = c.download_segmented(0x2000, 2, b"abcdefg", 0, T).unwrap();
    assert_eq!(f, req([0x21, 0x00, 0x20, 0x02, 7, 0, 0, 0]));
    let s = c.on_frame(&resp([0x60, 0x00, 0x20, 0x02, 0, 0, 0, 0]), 1);
    assert_eq!(
        s.send,
        Some(req([0x01, b'a', b'b', b'c', b'd', b'e', b'f', b'g']))
    );
    let s = c.on_frame(&resp([0x20, 0, 0, 0, 0, 0, 0, 0]), 2);
    assert_eq!(
        s.done,
        Some(Outcome::Downloaded {
            index: 0x2000,
            sub: 2
        })
    );
}

#[test]
fn every_server_abort_code_is_typed_and_sends_nothing() {
    let mut codes: Vec<(AbortCode, u32)> = ABORT_CODES.to_vec();
    codes.push((AbortCode::Other(0x0BAD_C0DE), 0x0BAD_C0DE));
    assert_eq!(codes.len(), 32);
    for (code, value) in codes {
        for upload in [true, false] {
            let mut c = SdoClient::new(node());
            if upload {
                c.upload(0x6071, 0, 0, T).unwrap();
            } else {
                c.download(0x6071, 0, &[1, 0], 0, T).unwrap();
            }
            let v = value.to_le_bytes();
            let s = c.on_frame(&resp([0x80, 0x71, 0x60, 0x00, v[0], v[1], v[2], v[3]]), 1);
            assert_eq!(s.send, None, "{code:?}");
            assert_eq!(s.done, failed(0x6071, 0, code, AbortOrigin::Server));
            assert!(!c.busy());
        }
    }
}

#[test]
fn timeout_sends_abort_05040000_per_object_timeout() {
    let mut c = SdoClient::new(node());
    c.upload(0x6041, 0, 1_000, T).unwrap();
    assert_eq!(c.poll(1_000 + T - 1), Step::default());
    let s = c.poll(1_000 + T);
    assert_eq!(s.send, Some(abort(0x6041, 0, 0x0504_0000)));
    assert_eq!(
        s.send.unwrap().payload(),
        &[0x80, 0x41, 0x60, 0x00, 0x00, 0x00, 0x04, 0x05]
    );
    assert_eq!(
        s.done,
        failed(0x6041, 0, AbortCode::Timeout, AbortOrigin::Client)
    );
    // A late response after our abort is ignored.
    assert_eq!(
        c.on_frame(&resp([0x4B, 0x41, 0x60, 0, 0x40, 0, 0, 0]), 200_000),
        Step::default()
    );
    // Store parameters (0x1010:01, "save") may take seconds: its own timeout.
    c.download(0x1010, 1, b"save", 0, 5_000_000).unwrap();
    assert_eq!(c.poll(4_999_999), Step::default());
    let s = c.poll(5_000_000);
    assert_eq!(s.send, Some(abort(0x1010, 1, 0x0504_0000)));
    assert_eq!(
        s.done,
        failed(0x1010, 1, AbortCode::Timeout, AbortOrigin::Client)
    );
    // The timeout restarts on every segment of a segmented transfer.
    c.upload(0x1008, 0, 0, T).unwrap();
    c.on_frame(&resp([0x41, 0x08, 0x10, 0, 20, 0, 0, 0]), 90_000);
    assert_eq!(c.poll(150_000), Step::default());
    let s = c.poll(190_000);
    assert_eq!(s.send, Some(abort(0x1008, 0, 0x0504_0000)));
}

#[test]
fn toggle_errors_abort_05030000() {
    // Upload: first segment must have t = 0.
    let mut c = SdoClient::new(node());
    c.upload(0x1008, 0, 0, T).unwrap();
    c.on_frame(&resp([0x41, 0x08, 0x10, 0, 20, 0, 0, 0]), 1);
    let s = c.on_frame(&resp([0x10, 1, 2, 3, 4, 5, 6, 7]), 2);
    assert_eq!(s.send, Some(abort(0x1008, 0, 0x0503_0000)));
    assert_eq!(
        s.done,
        failed(0x1008, 0, AbortCode::ToggleBit, AbortOrigin::Client)
    );
    // Download: the response must echo the segment's toggle.
    c.download(0x2000, 1, b"0123456789", 0, T).unwrap();
    c.on_frame(&resp([0x60, 0x00, 0x20, 0x01, 0, 0, 0, 0]), 1);
    let s = c.on_frame(&resp([0x30, 0, 0, 0, 0, 0, 0, 0]), 2);
    assert_eq!(s.send, Some(abort(0x2000, 1, 0x0503_0000)));
    assert_eq!(
        s.done,
        failed(0x2000, 1, AbortCode::ToggleBit, AbortOrigin::Client)
    );
}

/// One protocol-violation case: name, the exchange, and the expected index, sub, abort code.
type Violation = (
    &'static str,
    Box<dyn Fn(&mut SdoClient) -> Step>,
    u16,
    u8,
    AbortCode,
);

#[test]
fn protocol_violations_abort_with_their_codes() {
    let cases: Vec<Violation> = vec![
        (
            "wrong scs (upload response to a download)",
            Box::new(|c| {
                c.download(0x6060, 0, &[10], 0, T).unwrap();
                c.on_frame(&resp([0x4F, 0x60, 0x60, 0, 10, 0, 0, 0]), 1)
            }),
            0x6060,
            0,
            AbortCode::InvalidCommand,
        ),
        (
            "block transfer scs 6",
            Box::new(|c| {
                c.upload(0x6060, 0, 0, T).unwrap();
                c.on_frame(&resp([0xC0, 0x60, 0x60, 0, 0, 0, 0, 0]), 1)
            }),
            0x6060,
            0,
            AbortCode::InvalidCommand,
        ),
        (
            "short frame",
            Box::new(|c| {
                c.upload(0x6060, 0, 0, T).unwrap();
                c.on_frame(&Frame::new(0x585, &[0x4F, 0x60, 0x60, 0, 10]).unwrap(), 1)
            }),
            0x6060,
            0,
            AbortCode::InvalidCommand,
        ),
        (
            "announced size above the buffer",
            Box::new(|c| {
                c.upload(0x1008, 0, 0, T).unwrap();
                c.on_frame(&resp([0x41, 0x08, 0x10, 0, 0xE8, 0x03, 0, 0]), 1)
            }),
            0x1008,
            0,
            AbortCode::OutOfMemory,
        ),
        (
            "more data than announced",
            Box::new(|c| {
                c.upload(0x1008, 0, 0, T).unwrap();
                c.on_frame(&resp([0x41, 0x08, 0x10, 0, 5, 0, 0, 0]), 1);
                c.on_frame(&resp([0x01, 1, 2, 3, 4, 5, 6, 7]), 2)
            }),
            0x1008,
            0,
            AbortCode::LengthTooHigh,
        ),
        (
            "less data than announced",
            Box::new(|c| {
                c.upload(0x1008, 0, 0, T).unwrap();
                c.on_frame(&resp([0x41, 0x08, 0x10, 0, 10, 0, 0, 0]), 1);
                c.on_frame(&resp([0x01, 1, 2, 3, 4, 5, 6, 7]), 2)
            }),
            0x1008,
            0,
            AbortCode::LengthTooLow,
        ),
        (
            "response for another object",
            Box::new(|c| {
                c.upload(0x6061, 0, 0, T).unwrap();
                c.on_frame(&resp([0x4F, 0x60, 0x60, 0, 10, 0, 0, 0]), 1)
            }),
            0x6061,
            0,
            AbortCode::ParameterIncompatibility,
        ),
    ];
    for (what, run, index, sub, code) in cases {
        let mut c = SdoClient::new(node());
        let s = run(&mut c);
        assert_eq!(s.send, Some(abort(index, sub, code.code())), "{what}");
        assert_eq!(
            s.done,
            failed(index, sub, code, AbortOrigin::Client),
            "{what}"
        );
        assert!(!c.busy(), "{what}");
    }
    // Unbounded segmented upload (no size) longer than the buffer: out of memory.
    let mut c = SdoClient::new(node());
    c.upload(0x1008, 0, 0, T).unwrap();
    let mut s = c.on_frame(&resp([0x40, 0x08, 0x10, 0, 0, 0, 0, 0]), 1);
    let mut t = false;
    let mut n = 0;
    while s.done.is_none() {
        s = c.on_frame(&resp([u8::from(t) << 4, 1, 2, 3, 4, 5, 6, 7]), 2);
        t = !t;
        n += 1;
        assert!(n < 100);
    }
    assert_eq!(s.send, Some(abort(0x1008, 0, 0x0504_0005)));
    assert_eq!(
        s.done,
        failed(0x1008, 0, AbortCode::OutOfMemory, AbortOrigin::Client)
    );
}

#[test]
fn one_outstanding_request_and_other_ids_ignored() {
    let mut c = SdoClient::new(node());
    c.upload(0x6041, 0, 0, T).unwrap();
    assert_eq!(c.upload(0x6064, 0, 0, T), Err(StartError::Busy));
    assert_eq!(c.download(0x6060, 0, &[10], 0, T), Err(StartError::Busy));
    // A response of another node's server is not ours.
    let other = Frame::new(0x586, &[0x4B, 0x41, 0x60, 0, 0x40, 0, 0, 0]).unwrap();
    assert_eq!(c.on_frame(&other, 1), Step::default());
    assert!(c.busy());
    assert_eq!(c.download(0x1000, 0, &[], 0, T), Err(StartError::Busy));
    let mut c = SdoClient::new(node());
    assert_eq!(
        c.download(0x1000, 0, &[], 0, T),
        Err(StartError::BadLength(0))
    );
    assert_eq!(
        c.download(0x1000, 0, &[0; 257], 0, T),
        Err(StartError::BadLength(257))
    );
    // Explicit abort.
    c.upload(0x6041, 0, 0, T).unwrap();
    let s = c.abort(AbortCode::General);
    assert_eq!(s.send, Some(abort(0x6041, 0, 0x0800_0000)));
}
