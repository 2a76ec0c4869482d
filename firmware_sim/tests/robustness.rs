//! Property tests: no frame sequence makes a drive panic, every SDO request gets at most one
//! well-formed answer, and the statusword always decodes to a CiA 402 state.

use proptest::prelude::*;
use uwml_can::Frame;
use uwml_firmware_sim::{Drive, DriveParams};

fn frame_strategy() -> impl Strategy<Value = Frame> {
    // Ids concentrated on the ones the drive listens to (NMT, SYNC, SDO, RPDOs, heartbeats).
    let id = prop_oneof![
        Just(0x000u32),
        Just(0x080),
        Just(0x601),
        Just(0x201),
        Just(0x301),
        Just(0x77F),
        0u32..0x800,
    ];
    (id, proptest::collection::vec(any::<u8>(), 0..=8))
        .prop_map(|(id, d)| Frame::new(id, &d).unwrap())
}

fn valid_statusword(sw: u16) -> bool {
    let s = sw & 0x6F;
    let t = sw & 0x4F;
    matches!(t, 0x00 | 0x40 | 0x0F | 0x08) || matches!(s, 0x21 | 0x23 | 0x27 | 0x07)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn any_frames_never_panic_and_sdo_answers_are_single(frames in proptest::collection::vec(frame_strategy(), 1..200)) {
        let mut d = Drive::new(1, DriveParams::default()).unwrap();
        d.power_on(0);
        let mut out = Vec::new();
        d.drain_frames(&mut out);
        for (i, f) in frames.iter().enumerate() {
            let t = i as u64 * 250;
            d.set_feedback(0.3 * (i as f64).sin(), 0.1);
            d.on_frame(t, f);
            d.poll(t);
            out.clear();
            d.drain_frames(&mut out);
            let sdo: Vec<&Frame> = out.iter().filter(|g| g.id == 0x581).collect();
            prop_assert!(sdo.len() <= 1 + usize::from(f.id != 0x601), "{:?} -> {:?}", f, out);
            for g in sdo {
                prop_assert_eq!(g.len, 8);
                prop_assert!(uwml_canopen::sdo::SdoResponse::decode(g.payload()).is_ok(), "{:?}", g);
            }
            prop_assert!(valid_statusword(d.statusword()), "statusword 0x{:04X}", d.statusword());
            prop_assert!(d.joint_torque_nm().is_finite());
        }
    }
}
