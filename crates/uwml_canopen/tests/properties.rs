//! Property tests (proptest): no frame, however malformed, makes the SDO/EMCY/NMT/PDO decoders
//! or the master panic; valid frames round-trip through decode and encode.

mod common;

use proptest::prelude::*;
use uwml_can::Frame;
use uwml_canopen::cob::NodeId;
use uwml_canopen::emcy::Emcy;
use uwml_canopen::master::{Actions, BootOptions, Master};
use uwml_canopen::nmt::{Heartbeat, NmtRequest};
use uwml_canopen::pdo::{MapEntry, PdoMapping};
use uwml_canopen::sdo::{SdoRequest, SdoResponse};
use uwml_canopen::sdo_client::SdoClient;

fn frame() -> impl Strategy<Value = Frame> {
    (
        0u32..0x800,
        any::<bool>(),
        any::<bool>(),
        0u8..=8,
        any::<[u8; 8]>(),
    )
        .prop_map(|(id, ext, rtr, len, data)| {
            let mut d = [0u8; 8];
            d[..len as usize].copy_from_slice(&data[..len as usize]);
            Frame {
                id,
                extended: ext,
                rtr,
                len,
                data: d,
                timestamp_us: 0,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 20_000, ..ProptestConfig::default() })]

    #[test]
    fn decoders_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..16)) {
        let _ = SdoRequest::decode(&bytes);
        let _ = SdoResponse::decode(&bytes);
        let _ = Emcy::decode(&bytes);
    }

    #[test]
    fn sdo_frames_round_trip(b in any::<[u8; 8]>()) {
        if let Ok(r) = SdoResponse::decode(&b) {
            prop_assert_eq!(SdoResponse::decode(&r.encode()).unwrap(), r);
        }
        if let Ok(r) = SdoRequest::decode(&b) {
            prop_assert_eq!(SdoRequest::decode(&r.encode()).unwrap(), r);
        }
        let e = Emcy::decode(&b).unwrap();
        prop_assert_eq!(e.encode(), b);
    }

    #[test]
    fn frame_decoders_never_panic(f in frame()) {
        let _ = Emcy::decode_frame(&f);
        let _ = Heartbeat::decode(&f);
        let _ = NmtRequest::decode(&f);
        let m = PdoMapping::new(&[MapEntry::new(0x6064, 0, 32), MapEntry::new(0x606C, 0, 17)]).unwrap();
        let mut out = [0u64; 8];
        let _ = m.unpack(f.payload(), &mut out);
    }

    #[test]
    fn sdo_client_survives_any_response_sequence(
        frames in proptest::collection::vec(any::<[u8; 8]>(), 1..40),
        upload in any::<bool>(),
        len in 1usize..40,
    ) {
        let node = NodeId::new(5).unwrap();
        let mut c = SdoClient::new(node);
        let data = vec![0xA5u8; len];
        let _ = if upload { c.upload(0x1008, 0, 0, 100_000) } else { c.download(0x1008, 0, &data, 0, 100_000) };
        for (k, b) in frames.iter().enumerate() {
            let s = c.on_frame(&Frame::new(0x585, b).unwrap(), k as u64);
            if let Some(f) = s.send {
                prop_assert_eq!(f.id, 0x605);
                prop_assert_eq!(f.len, 8);
            }
            if s.done.is_some() {
                prop_assert!(!c.busy());
            }
        }
        let s = c.poll(10_000_000);
        prop_assert!(!c.busy());
        let _ = s;
    }

    #[test]
    fn master_survives_any_frames(frames in proptest::collection::vec(frame(), 0..200)) {
        let mut m = Master::new(common::config(&[1, 2, 3]));
        let mut out = Actions::new();
        m.start_boot(BootOptions::default(), 0, &mut out);
        let mut t = 0;
        for chunk in frames.chunks(7) {
            out.clear();
            t += 1000;
            m.on_sync(t, &mut out);
            m.poll(t, chunk, &mut out);
            m.finish_cycle(&[1.0, f64::NAN, 1e9], &mut out);
        }
    }
}
