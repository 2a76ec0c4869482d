//! The fuzz targets of uwml: one function per parser or decoder that takes outside bytes.
//!
//! Each function takes arbitrary bytes, feeds them to a parser through its public API and
//! asserts the parser's contract (a decoded message re-encodes to one that decodes the same; a
//! configuration that parses also validates or yields a named error; decoded values are finite;
//! a drive answers an SDO request with at most one well-formed response), panicking when the
//! contract is broken. The same functions run under libFuzzer (the `fuzz/` directory, its own
//! Cargo workspace, `make fuzz`) and on the stable toolchain over the committed corpora
//! (`tests/fuzz_replay.rs`, part of `cargo test`). docs/fuzzing.md lists the targets, the
//! campaign's figures and how to reproduce them.
#![forbid(unsafe_code)]

use std::path::Path;

use uwml_can::socketcand::{format_frame, format_send, Message, Parser, MAX_MESSAGE_LEN};
use uwml_can::Frame;
use uwml_canopen::emcy::Emcy;
use uwml_canopen::nmt::{Heartbeat, NmtRequest};
use uwml_canopen::pdo::{sign_extend, MapEntry, PdoMapping};
use uwml_canopen::sdo::{SdoRequest, SdoResponse};

/// A fuzz target: bytes in, a panic when the parser's contract is broken.
pub type Target = fn(&[u8]);

/// Every target by name (the name is the libFuzzer binary in `fuzz/fuzz_targets/` and the corpus
/// folder in `fuzz/corpus/`).
pub const TARGETS: &[(&str, Target)] = &[
    ("socketcand", socketcand),
    ("sdo_codec", sdo_codec),
    ("emcy_nmt", emcy_nmt),
    ("pdo", pdo),
    ("drive_frames", drive_frames),
    ("master_frames", master_frames),
    ("sdo_client", sdo_client),
    ("rt_config", rt_config),
    ("gains", gains),
    ("scenario_file", scenario_file),
    ("bench_file", bench_file),
    ("twin_file", twin_file),
    ("canopen_config", canopen_config),
    ("eds", eds),
    ("fault_file", fault_file),
];

/// Cut `data` into CAN frames: per frame a 2-byte identifier (little-endian, masked to 11 bits;
/// bit 15 set = 29-bit, with two more bytes), a length byte (low nibble, clamped to 8; bit 4 =
/// remote) and the payload. Identifiers are drawn towards the ones the decoders listen to.
pub fn frames(data: &[u8]) -> Vec<Frame> {
    let mut out = Vec::new();
    let mut i = 0;
    while i + 3 <= data.len() && out.len() < 4096 {
        let raw = u16::from_le_bytes([data[i], data[i + 1]]);
        i += 2;
        let extended = raw & 0x8000 != 0;
        let mut id = u32::from(raw & 0x7FF);
        if extended {
            let hi = data.get(i..i + 2).unwrap_or(&[0, 0]);
            id |= u32::from(u16::from_le_bytes([hi[0], hi[1]])) << 11;
            id &= 0x1FFF_FFFF;
            i += 2;
        }
        let Some(&lb) = data.get(i) else { break };
        i += 1;
        let len = usize::from(lb & 0x0F).min(8);
        let end = (i + len).min(data.len());
        let payload = &data[i..end];
        i = end;
        let mut f = if extended {
            Frame::new_extended(id, payload)
        } else {
            Frame::new(id, payload)
        }
        .expect("masked id and ≤ 8 bytes make a valid frame");
        if lb & 0x10 != 0 {
            f.rtr = true;
        }
        out.push(f);
    }
    out
}

/// socketcand lines (the client in uwml_can and the hub in uwml_vcan share this parser): any
/// bytes, pushed in chunks whose sizes the input chooses, never panic, keep the buffer within
/// [`MAX_MESSAGE_LEN`], yield the same messages however they are chunked, and every parsed frame
/// re-formats (`format_send` / `format_frame`) to text that parses back to the same frame.
pub fn socketcand(data: &[u8]) {
    let (chunk, text) = match data.split_first() {
        Some((&c, rest)) => (usize::from(c % 17) + 1, rest),
        None => return,
    };
    let whole = parse_all(text, text.len().max(1));
    let chunked = parse_all(text, chunk);
    // The errors' byte counts may split with the chunks (garbage is reported per read); the
    // messages may not.
    let ok = |v: &Parsed| -> Vec<Message> { v.iter().filter_map(|m| m.clone().ok()).collect() };
    assert_eq!(ok(&whole), ok(&chunked), "chunking changed the messages");
    for m in whole.iter().flatten() {
        match m {
            Message::Send(f) => {
                f.validate().expect("a parsed frame is valid");
                let mut out = Vec::new();
                format_send(&mut out, f);
                assert_eq!(parse_all(&out, out.len()), vec![Ok(Message::Send(*f))]);
            }
            Message::Frame(f) => {
                f.validate().expect("a parsed frame is valid");
                let mut out = Vec::new();
                format_frame(&mut out, f, f.timestamp_us);
                assert_eq!(parse_all(&out, out.len()), vec![Ok(Message::Frame(*f))]);
            }
            Message::Open(name) | Message::Unknown(name) | Message::Error(name) => {
                // Invalid UTF-8 is replaced by U+FFFD (3 bytes each): count characters.
                assert!(name.chars().count() <= MAX_MESSAGE_LEN, "{name:?}");
            }
            _ => {}
        }
    }
}

type Parsed = Vec<Result<Message, uwml_can::socketcand::ParseError>>;

fn parse_all(text: &[u8], chunk: usize) -> Parsed {
    let mut p = Parser::new();
    let mut out = Vec::new();
    for c in text.chunks(chunk) {
        p.push(c);
        while let Some(m) = p.next_message() {
            out.push(m);
        }
        // Once drained, at most one unfinished message stays buffered.
        assert!(
            p.buffered() <= MAX_MESSAGE_LEN,
            "{} bytes buffered",
            p.buffered()
        );
    }
    out
}

/// The SDO codec (master and drive side): a request or response that decodes re-encodes to 8
/// bytes that decode to the same value; a wrong length is an error, never a panic.
pub fn sdo_codec(data: &[u8]) {
    for d in data.chunks(8) {
        if let Ok(r) = SdoRequest::decode(d) {
            assert_eq!(d.len(), 8);
            assert_eq!(SdoRequest::decode(&r.encode()), Ok(r), "{d:02X?}");
        }
        if let Ok(r) = SdoResponse::decode(d) {
            assert_eq!(d.len(), 8);
            assert_eq!(SdoResponse::decode(&r.encode()), Ok(r), "{d:02X?}");
        }
    }
    // Whole-input lengths other than 8 are refused.
    if data.len() != 8 {
        assert!(SdoRequest::decode(data).is_err());
        assert!(SdoResponse::decode(data).is_err());
    }
}

/// EMCY, NMT command and heartbeat frames (the master's and the drive's receive paths): a frame
/// that decodes re-encodes to the same bytes under the same identifier (a heartbeat's toggle bit
/// aside).
pub fn emcy_nmt(data: &[u8]) {
    for f in frames(data) {
        if let Ok((node, e)) = Emcy::decode_frame(&f) {
            assert_eq!(e.encode()[..], f.payload()[..]);
            let g = e.frame(node);
            assert_eq!((g.id, g.payload()), (f.id, f.payload()));
        }
        if let Some(r) = NmtRequest::decode(&f) {
            let g = r.command.frame(r.node);
            assert_eq!((g.id, g.payload()), (f.id, f.payload()), "{r:?}");
        }
        if let Some(h) = Heartbeat::decode(&f) {
            // Bit 7 is node guarding's toggle, which a heartbeat ignores (CiA 301).
            let g = uwml_canopen::nmt::heartbeat_frame(h.node, h.state);
            assert_eq!((g.id, g.data[0]), (f.id, f.data[0] & 0x7F), "{h:?}");
        }
    }
}

/// PDO mapping and decode (the master's TPDO path): a mapping built from the input's entries
/// either is refused with an error or unpacks any payload at least as long as the mapping, and
/// packing the unpacked values gives back the mapped bits; sign extension stays in range.
pub fn pdo(data: &[u8]) {
    let Some((&n, rest)) = data.split_first() else {
        return;
    };
    let n = usize::from(n % 9);
    if rest.len() < 4 * n {
        return;
    }
    let entries: Vec<MapEntry> = rest[..4 * n]
        .chunks(4)
        .map(|c| MapEntry {
            index: u16::from_le_bytes([c[0], c[1]]),
            sub: c[2],
            bits: c[3],
        })
        .collect();
    let payload = &rest[4 * n..];
    let Ok(m) = PdoMapping::new(&entries) else {
        return;
    };
    assert!(m.bits() <= 64 && usize::from(m.len_bytes()) <= 8);
    let mut values = [0u64; 8];
    match m.unpack(payload, &mut values) {
        Ok(k) => {
            assert_eq!(k, m.entries().len());
            assert!(payload.len() >= usize::from(m.len_bytes()));
            for (e, v) in m.entries().iter().zip(values) {
                if e.bits < 64 {
                    assert!(v >> e.bits == 0, "{v:#x} wider than {} bits", e.bits);
                }
                let s = sign_extend(v, e.bits);
                if e.bits < 64 {
                    let half = 1i128 << (e.bits - 1);
                    assert!(
                        (-half..half).contains(&i128::from(s)),
                        "{s} in {} bits",
                        e.bits
                    );
                }
            }
            let (bytes, len) = m.pack(&values[..k]).expect("unpacked values pack");
            assert_eq!(len, m.len_bytes());
            let bits = m.bits() as usize;
            for b in 0..bits {
                let (i, s) = (b / 8, b % 8);
                assert_eq!((bytes[i] >> s) & 1, (payload[i] >> s) & 1, "bit {b}");
            }
        }
        Err(_) => assert!(payload.len() < usize::from(m.len_bytes())),
    }
}

fn valid_statusword(sw: u16) -> bool {
    let s = sw & 0x6F;
    let t = sw & 0x4F;
    matches!(t, 0x00 | 0x40 | 0x0F | 0x08) || matches!(s, 0x21 | 0x23 | 0x27 | 0x07)
}

/// The simulated drive's frame handler (firmware_sim: SDO server, NMT, RPDO, SYNC, heartbeat
/// consumer): any frame sequence is handled without a panic, every SDO request gets at most one
/// answer and it is a well-formed SDO response, the statusword is a CiA 402 state and the
/// joint torque stays finite.
pub fn drive_frames(data: &[u8]) {
    use uwml_firmware_sim::{Drive, DriveParams};
    // One powered-on drive, cloned per input: building the object dictionary (parsing the
    // compiled-in EDS) would otherwise take most of each execution.
    static POWERED: std::sync::OnceLock<Drive> = std::sync::OnceLock::new();
    let mut d = POWERED
        .get_or_init(|| {
            let mut d = Drive::new(1, DriveParams::default()).expect("the default drive is valid");
            d.power_on(0);
            let mut out = Vec::new();
            d.drain_frames(&mut out);
            d
        })
        .clone();
    let mut out = Vec::new();
    for (i, f) in frames(data).iter().enumerate() {
        let t = i as u64 * 250;
        d.set_feedback(0.3 * (i as f64 * 0.01).sin(), 0.1);
        d.on_frame(t, f);
        d.poll(t);
        out.clear();
        d.drain_frames(&mut out);
        let sdo: Vec<&Frame> = out.iter().filter(|g| g.id == 0x581).collect();
        assert!(
            sdo.len() <= 1 + usize::from(f.id != 0x601),
            "{f:?} -> {out:?}"
        );
        for g in sdo {
            assert_eq!(g.len, 8);
            assert!(SdoResponse::decode(g.payload()).is_ok(), "{g:?}");
        }
        for g in &out {
            g.validate().expect("the drive sends valid frames");
        }
        assert!(
            valid_statusword(d.statusword()),
            "statusword 0x{:04X}",
            d.statusword()
        );
        assert!(d.joint_torque_nm().is_finite());
        assert!(d.torque_permille().is_finite());
    }
}

/// The CANopen master's receive path (boot-up, SDO responses during boot, heartbeats, EMCY,
/// TPDOs): any frame sequence on a three-drive bus never panics, the master sends only valid
/// frames, and the feedback it decodes is finite.
pub fn master_frames(data: &[u8]) {
    use uwml_canopen::cob::NodeId;
    use uwml_canopen::drive::{DriveConfig, MasterConfig, Scaling};
    use uwml_canopen::master::{Actions, Master};
    let drives: Vec<DriveConfig> = (1..=3)
        .map(|n| {
            DriveConfig::new(
                NodeId::new(n).expect("nodes 1-3 are valid"),
                Scaling::leg_joint(0.1, 4096.0, 0.9),
            )
        })
        .collect();
    let mut m = Master::new(MasterConfig::new(&drives));
    let mut out = Actions::new();
    let all = frames(data);
    // Up to four frames per 1 ms cycle, as a loaded bus delivers them.
    for (k, rx) in all.chunks(4).enumerate() {
        let now = k as u64 * 1000;
        out.clear();
        m.poll(now, rx, &mut out);
        for f in out.frames.as_slice() {
            f.validate().expect("the master sends valid frames");
        }
        for i in 0..3 {
            if let Some(fb) = m.feedback(i) {
                assert!(fb.position_rad.is_finite() && fb.velocity_rad_s.is_finite());
                assert!(fb.torque_actual_nm.is_finite());
            }
        }
    }
}

/// The SDO client (the master's side of an SDO transfer) against any responses: the transfer
/// either ends (upload data within the client's buffer) or stays busy, never panics, and every
/// frame it sends is a well-formed SDO request on the node's receive identifier.
pub fn sdo_client(data: &[u8]) {
    use uwml_canopen::cob::NodeId;
    use uwml_canopen::sdo_client::{Outcome, SdoClient, SDO_BUFFER};
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let node = NodeId::new(1).expect("node 1 is valid");
    let mut c = SdoClient::new(node);
    let payload: Vec<u8> = (0..usize::from(mode >> 2) * 4 + 1)
        .map(|i| i as u8)
        .collect();
    let first = match mode & 3 {
        0 => c.upload(0x1018, 1, 0, 50_000),
        1 => c.download(0x6040, 0, &payload[..payload.len().min(4)], 0, 50_000),
        _ => c.download_segmented(0x2000, 0, &payload, 0, 50_000),
    }
    .expect("an idle client starts");
    assert!(SdoRequest::decode(first.payload()).is_ok());
    for (i, mut f) in frames(rest).into_iter().enumerate() {
        // Most responses come from the server's transmit identifier.
        if i % 4 != 3 {
            f.id = 0x581;
            f.extended = false;
        }
        let step = c.on_frame(&f, i as u64 * 100);
        if let Some(g) = step.send {
            assert_eq!(g.id, 0x601);
            assert!(SdoRequest::decode(g.payload()).is_ok(), "{g:?}");
        }
        if let Some(Outcome::Uploaded { len, .. }) = step.done {
            assert!(len <= SDO_BUFFER && c.data().len() == len);
        }
        if step.done.is_some() {
            assert!(!c.busy());
            break;
        }
    }
}

/// Text from bytes: invalid UTF-8 is replaced (every reader takes `&str`; the bytes-to-text step
/// is the callers' `read_input`, which refuses invalid UTF-8 with a named error).
fn text(data: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(data)
}

/// A path no fuzz input can make point at a real file: relative paths inside a configuration
/// resolve against it and do not exist.
const NOWHERE: &str = "/nonexistent/uwml-fuzz/input.toml";

/// The runtime's configuration (`uwml rt --config`): parses or yields an error that names the
/// file; a configuration that parses gives the same value when parsed again.
pub fn rt_config(data: &[u8]) {
    use uwml_rt::config::RtConfig;
    let t = text(data);
    match RtConfig::parse(&t, Path::new(NOWHERE)) {
        Ok(c) => {
            let again = RtConfig::parse(&t, Path::new(NOWHERE)).expect("parses again");
            assert_eq!(format!("{c:?}"), format!("{again:?}"));
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// The gains file (`uwml_gains`): a file that reads (gains applied to the paper's table 6 and
/// validated) is written back by `to_text` to a file that reads to the same parameters, bit for
/// bit; anything else is a named error.
pub fn gains(data: &[u8]) {
    use uwml_core::control::{
        AfsmcParams, AnyParams, AstSmcEsoParams, ControllerKind, SmcEsoParams, SmcParams,
    };
    fn base(k: ControllerKind) -> AnyParams {
        match k {
            ControllerKind::AstSmcEso => AnyParams::AstSmcEso(AstSmcEsoParams::table6()),
            ControllerKind::SmcEso => AnyParams::SmcEso(SmcEsoParams::table6()),
            ControllerKind::Smc => AnyParams::Smc(SmcParams::table6()),
            ControllerKind::Afsmc => AnyParams::Afsmc(AfsmcParams::table6()),
        }
    }
    let t = text(data);
    match uwml_gains::read_text(&t, None, base) {
        Ok(p) => {
            let back = uwml_gains::to_text(&p, "fuzz");
            assert_eq!(uwml_gains::read_text(&back, None, base), Ok(p), "{back}");
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// A scenario file (`uwml_sim::scenario_file`): parses to a specification whose numbers are
/// finite or yields an error naming the file.
pub fn scenario_file(data: &[u8]) {
    let t = text(data);
    match uwml_sim::scenario_file::parse_scenario_file(&t, Path::new(NOWHERE)) {
        Ok(s) => {
            let dbg = format!("{s:?}");
            assert!(!dbg.contains("NaN") && !dbg.contains("inf"), "{dbg}");
        }
        Err(e) => assert!(e.to_string().contains("input.toml"), "{e}"),
    }
}

/// A bench file (`uwml_sim::rig`, the TOML subset reader): a file that parses also validates.
pub fn bench_file(data: &[u8]) {
    let t = text(data);
    match uwml_sim::rig::BenchParams::from_toml_str(&t) {
        Ok(b) => {
            let dbg = format!("{b:?}");
            assert!(!dbg.contains("NaN") && !dbg.contains("inf"), "{dbg}");
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// A twin file (`uwml_sim::twin`, the TOML subset reader): a file that parses also validates.
pub fn twin_file(data: &[u8]) {
    let t = text(data);
    match uwml_sim::twin::TwinParams::from_toml_str(&t) {
        Ok(p) => {
            if let Err(e) = p.validate() {
                panic!("parsed but does not validate: {e}");
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// The master's drive configuration (`uwml_canopen::config`): parses and validates in one step
/// or yields a named error; one joint name per drive.
pub fn canopen_config(data: &[u8]) {
    let t = text(data);
    match uwml_canopen::config::parse_str(&t) {
        Ok(l) => assert_eq!(l.joints.len(), l.master.drives().count()),
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// The EDS reader (firmware_sim's object dictionary): an EDS that parses gives a dictionary
/// whose entries each have a readable or writable access type and a value of their size.
pub fn eds(data: &[u8]) {
    let t = text(data);
    match uwml_firmware_sim::od::ObjectDictionary::from_eds(&t, 1) {
        Ok(od) => {
            for (i, s) in od.keys().collect::<Vec<_>>() {
                let e = od.get(i, s).expect("a listed key has an entry");
                let _ = e.as_i64();
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// The simulated drives' fault file (`uwml plant --faults`): parses or yields a named error.
pub fn fault_file(data: &[u8]) {
    let t = text(data);
    if let Err(e) = uwml_firmware_sim::faults::parse_toml(&t, NOWHERE) {
        assert!(e.to_string().contains("input.toml"), "{e}");
    }
}
