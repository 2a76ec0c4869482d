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

/// A bench file with `h_s = 1e-300` (inside the bench reader's (0, 0.1] s) is refused where the
/// period is used, with the key, the value, the unit and the range (before: the drives' clock
/// advanced by 0 µs per period and `uwml plant` spun at 99 % CPU, deaf to SIGINT); a duration
/// or hold outside its range is refused the same way.
#[test]
fn absurd_periods_and_durations_are_refused() {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios/paper-experiment.bench.toml");
    let text = std::fs::read_to_string(&src).unwrap();
    let dir = std::env::temp_dir().join(format!("uwml_fs_period_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (h, ok) in [("1e-300", false), ("1e-5", false), ("0.001", true)] {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with("h_s"))
            .unwrap();
        let f = dir.join(format!("h{h}.bench.toml"));
        std::fs::write(&f, text.replace(line, &format!("h_s = {h}"))).unwrap();
        let args: Vec<String> = ["--bus", "mem://fs_period", "--lockstep", "--scenario"]
            .iter()
            .map(|s| s.to_string())
            .chain([f.to_str().unwrap().to_string()])
            .collect();
        let a = uwml_firmware_sim::cli::parse_args(&args).unwrap().unwrap();
        let r = uwml_firmware_sim::DriveBusSim::new(&a.plant);
        if ok {
            assert!(r.is_ok(), "{h}");
            continue;
        }
        let e = r.err().expect("refused").to_string();
        assert!(
            e.contains("timing.h_s") && e.contains(" s") && e.contains("[1e-4, 0.1]"),
            "{h}: {e}"
        );
    }
    let a = uwml_firmware_sim::cli::parse_args(
        &["--bus", "mem://fs_dur", "--lockstep"].map(String::from),
    )
    .unwrap()
    .unwrap();
    let stop = std::sync::atomic::AtomicBool::new(false);
    for (d, hold) in [
        (Some(f64::NAN), 2.0),
        (Some(1e300), 2.0),
        (None, 1e300),
        (None, f64::NAN),
    ] {
        let mut sim = uwml_firmware_sim::DriveBusSim::new(&a.plant).unwrap();
        let b = uwml_can::open("mem://fs_dur").unwrap();
        let Err(e) = uwml_firmware_sim::bus_sim::run(b, &mut sim, true, d, hold, &stop) else {
            panic!("{d:?} s, hold {hold} s: accepted");
        };
        let e = e.to_string();
        assert!(e.contains("allowed") && e.contains(" s"), "{e}");
    }
}

/// `--faults /dev/zero` is refused after 1 MiB (before: read until out of memory).
#[test]
fn the_fault_file_read_is_bounded() {
    let args: Vec<String> = ["--bus", "mem://fs_zero", "--faults", "/dev/zero"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let Err(m) = uwml_firmware_sim::cli::parse_args(&args) else {
        panic!("accepted");
    };
    assert!(m.contains("/dev/zero") && m.contains("1 MiB"), "{m}");
}
