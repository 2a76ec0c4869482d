//! The socketcand parser never panics and stays bounded on any byte sequence.
//!
//! Tools and counts (docs/can.md):
//! - `seeded_fuzz_two_million_inputs`: an in-test xorshift64* generator (seed fixed, so a failure
//!   replays), 2 000 000 inputs — half uniformly random bytes (biased towards the protocol's
//!   alphabet), half valid messages with 1–4 random mutations (byte flips, insertions, deletions,
//!   truncation, splicing) — each fed in random-sized chunks. Runs in the optimised test profile.
//! - proptest: `any_bytes_never_panic` (4096 cases), `send_round_trip`, `frame_round_trip`
//!   (1024 cases each), `chunking_does_not_change_the_messages` (1024 cases).

use proptest::prelude::*;
use uwml_can::socketcand::{format_frame, format_send, Message, Parser, MAX_MESSAGE_LEN};
use uwml_can::Frame;

/// xorshift64* (Vigna): small, fast, reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

const ALPHABET: &[u8] = b"<> 0123456789abcdefABCDEF.#\n\thiokendframesrawmodeopenchoerror";

fn valid_message(rng: &mut Rng) -> Vec<u8> {
    let mut out = Vec::new();
    let n = rng.below(9);
    let data: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
    let frame = if rng.below(2) == 0 {
        Frame::new(rng.below(0x800) as u32, &data).unwrap()
    } else {
        Frame::new_extended((rng.next() & 0x1FFF_FFFF) as u32, &data).unwrap()
    };
    match rng.below(8) {
        0 => format_send(&mut out, &frame),
        1 => format_frame(&mut out, &frame, rng.next() >> rng.below(64)),
        2 => out.extend_from_slice(b"< hi >"),
        3 => out.extend_from_slice(b"< ok >"),
        4 => out.extend_from_slice(b"< open vcan0 >"),
        5 => out.extend_from_slice(b"< rawmode >"),
        6 => {
            // python-can's spelling: unpadded lower-case bytes.
            let words: Vec<String> = frame.payload().iter().map(|b| format!("{b:x}")).collect();
            out.extend_from_slice(
                format!(
                    "< send {:03X} {} {} >",
                    frame.id & 0x7FF,
                    n,
                    words.join(" ")
                )
                .as_bytes(),
            );
        }
        _ => out.extend_from_slice(b"< error 20000040 1.000000 >"),
    }
    out
}

fn mutate(rng: &mut Rng, msg: &mut Vec<u8>) {
    for _ in 0..1 + rng.below(4) {
        match rng.below(6) {
            0 if !msg.is_empty() => {
                let i = rng.below(msg.len());
                msg[i] ^= 1 << rng.below(8);
            }
            1 => {
                let i = rng.below(msg.len() + 1);
                msg.insert(i, ALPHABET[rng.below(ALPHABET.len())]);
            }
            2 if !msg.is_empty() => {
                let i = rng.below(msg.len());
                msg.remove(i);
            }
            3 => {
                let n = rng.below(msg.len() + 1);
                msg.truncate(n);
            }
            4 => {
                let other = valid_message(rng);
                let i = rng.below(msg.len() + 1);
                let j = rng.below(other.len() + 1);
                msg.splice(i..i, other[..j].iter().copied());
            }
            _ => {
                let i = rng.below(msg.len() + 1);
                msg.insert(i, rng.next() as u8);
            }
        }
    }
}

/// Feed `input` in chunks; drain everything; check the buffer bound. Returns messages parsed.
fn feed(p: &mut Parser, rng: &mut Rng, input: &[u8]) -> usize {
    let mut ok = 0;
    let mut rest = input;
    while !rest.is_empty() {
        let n = 1 + rng.below(rest.len().min(64));
        p.push(&rest[..n]);
        rest = &rest[n..];
        while let Some(m) = p.next_message() {
            if let Ok(Message::Send(f)) | Ok(Message::Frame(f)) = m {
                // Whatever parses is a valid frame.
                assert!(f.validate().is_ok(), "{f:?}");
            }
            ok += usize::from(m.is_ok());
        }
        // Only an unfinished message (plus the last chunk) stays buffered.
        assert!(
            p.buffered() <= MAX_MESSAGE_LEN + 64,
            "buffered {}",
            p.buffered()
        );
    }
    ok
}

#[test]
fn seeded_fuzz_two_million_inputs() {
    const INPUTS: usize = 2_000_000;
    let mut rng = Rng(0x5EED_CAFE_F00D_0001);
    let mut parser = Parser::new();
    let mut parsed = 0usize;
    let mut input = Vec::with_capacity(512);
    for k in 0..INPUTS {
        input.clear();
        if k % 2 == 0 {
            let len = rng.below(200);
            for _ in 0..len {
                let b = if rng.below(4) == 0 {
                    rng.next() as u8
                } else {
                    ALPHABET[rng.below(ALPHABET.len())]
                };
                input.push(b);
            }
        } else {
            for _ in 0..1 + rng.below(3) {
                input.extend(valid_message(&mut rng));
            }
            mutate(&mut rng, &mut input);
        }
        parsed += feed(&mut parser, &mut rng, &input);
        // A fresh parser now and then, so state from earlier garbage does not mask bugs.
        if k % 1000 == 0 {
            parser = Parser::new();
        }
    }
    println!(
        "parser fuzz: {INPUTS} inputs (seeded xorshift64*), {parsed} messages parsed, no panic"
    );
    // The mutated half keeps many messages intact: a generator that produced only garbage would
    // not exercise the success paths.
    assert!(parsed > INPUTS / 4, "only {parsed} messages parsed");
}

#[test]
fn valid_streams_parse_exactly() {
    // Unmutated messages concatenated must all parse, in order, whatever the chunking.
    let mut rng = Rng(42);
    for _ in 0..20_000 {
        let mut stream = Vec::new();
        let mut expect = 0;
        for _ in 0..1 + rng.below(5) {
            stream.extend(valid_message(&mut rng));
            expect += 1;
        }
        let mut p = Parser::new();
        assert_eq!(
            feed(&mut p, &mut rng, &stream),
            expect,
            "{}",
            String::from_utf8_lossy(&stream)
        );
        assert_eq!(p.buffered(), 0);
    }
}

fn arb_frame() -> impl Strategy<Value = Frame> {
    (
        any::<bool>(),
        any::<u32>(),
        proptest::collection::vec(any::<u8>(), 0..=8),
    )
        .prop_map(|(ext, id, data)| {
            if ext {
                Frame::new_extended(id & 0x1FFF_FFFF, &data).unwrap()
            } else {
                Frame::new(id & 0x7FF, &data).unwrap()
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]
    #[test]
    fn any_bytes_never_panic(chunks in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..300), 0..8)) {
        let mut p = Parser::new();
        for c in &chunks {
            p.push(c);
            while p.next_message().is_some() {}
            prop_assert!(p.buffered() <= MAX_MESSAGE_LEN + 300);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]
    #[test]
    fn send_round_trip(f in arb_frame()) {
        let mut out = Vec::new();
        format_send(&mut out, &f);
        let mut p = Parser::new();
        p.push(&out);
        prop_assert_eq!(p.next_message(), Some(Ok(Message::Send(f))));
        prop_assert_eq!(p.next_message(), None);
    }

    #[test]
    fn frame_round_trip(f in arb_frame(), t_us in any::<u64>()) {
        let mut out = Vec::new();
        format_frame(&mut out, &f, t_us);
        let mut p = Parser::new();
        p.push(&out);
        let want = Frame { timestamp_us: t_us, ..f };
        prop_assert_eq!(p.next_message(), Some(Ok(Message::Frame(want))));
    }

    #[test]
    fn chunking_does_not_change_the_messages(frames in proptest::collection::vec(arb_frame(), 1..20), cuts in proptest::collection::vec(any::<usize>(), 0..10)) {
        let mut stream = Vec::new();
        for (i, f) in frames.iter().enumerate() {
            format_frame(&mut stream, f, i as u64 * 1000);
        }
        let mut cuts: Vec<usize> = cuts.into_iter().map(|c| c % (stream.len() + 1)).collect();
        cuts.sort_unstable();
        let mut p = Parser::new();
        let mut got = Vec::new();
        let mut last = 0;
        for c in cuts.into_iter().chain(std::iter::once(stream.len())) {
            p.push(&stream[last..c]);
            last = c;
            while let Some(m) = p.next_message() {
                got.push(m);
            }
        }
        let want: Vec<_> = frames.iter().enumerate().map(|(i, f)| Ok(Message::Frame(Frame { timestamp_us: i as u64 * 1000, ..*f }))).collect();
        prop_assert_eq!(got, want);
    }
}
