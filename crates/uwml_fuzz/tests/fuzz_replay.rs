//! Every committed corpus and seed file (fuzz/corpus/TARGET/*, fuzz/seeds/TARGET/*) replayed through its target on the stable
//! toolchain: the inputs libFuzzer kept for coverage, and any input that once crashed, stay
//! checked by `cargo test` without cargo-fuzz. docs/fuzzing.md says how the corpora were made.

use std::path::PathBuf;

fn corpus_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus")
}

#[test]
fn every_target_has_a_corpus_and_every_input_keeps_the_contract() {
    let root = corpus_root();
    let mut total = 0usize;
    for (name, target) in uwml_fuzz::TARGETS {
        let dir = root.join(name);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e} (every target has a corpus)", dir.display()))
            .map(|e| e.expect("a readable directory entry").path())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{}: empty corpus", dir.display());
        for f in &files {
            let data = std::fs::read(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            // A failing input names itself before the target's own panic message.
            let r = std::panic::catch_unwind(|| target(&data));
            assert!(r.is_ok(), "{name}: {} breaks the contract", f.display());
        }
        // The seeds too: some are longer than the long runs' -max_len (the whole EDS).
        let seeds = root.join("../seeds").join(name);
        if let Ok(rd) = std::fs::read_dir(&seeds) {
            for e in rd {
                let f = e.expect("a readable directory entry").path();
                let data = std::fs::read(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
                let r = std::panic::catch_unwind(|| target(&data));
                assert!(r.is_ok(), "{name}: {} breaks the contract", f.display());
                total += 1;
            }
        }
        total += files.len();
    }
    eprintln!(
        "fuzz_replay: {total} corpus inputs over {} targets",
        uwml_fuzz::TARGETS.len()
    );
}

#[test]
fn every_target_has_a_libfuzzer_binary() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/fuzz_targets");
    for (name, _) in uwml_fuzz::TARGETS {
        let src = std::fs::read_to_string(dir.join(format!("{name}.rs")))
            .unwrap_or_else(|e| panic!("fuzz/fuzz_targets/{name}.rs: {e}"));
        assert!(
            src.contains(&format!("uwml_fuzz::{name}(")),
            "{name}.rs calls another target"
        );
    }
}

#[test]
fn empty_and_tiny_inputs_keep_the_contract() {
    for (_, target) in uwml_fuzz::TARGETS {
        for data in [
            &b""[..],
            b"\0",
            b"<",
            b"[",
            b"\xff\xff\xff",
            b"\x00\x06\x08\x40\x00\x10",
        ] {
            target(data);
        }
    }
}
