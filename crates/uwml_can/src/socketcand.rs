//! The socketcand ASCII protocol (raw mode): a streaming parser that never panics, and the
//! formatter. Shared by the `socketcand://` client and the `uwml vcan` hub.
//!
//! Every message is `< … >` with space-separated words and no newline (docs/can.md "A virtual bus
//! without kernel CAN"):
//! - server → client: `< hi >`, `< ok >`, `< frame ID SEC.USEC DATA >` (DATA contiguous
//!   upper-case hex; an empty frame has two spaces: `< frame 080 12.000000  >`), `< echo >`,
//!   `< error … >`;
//! - client → server: `< open NAME >`, `< rawmode >`, `< send ID DLC b0 b1 … >` (bytes in hex,
//!   python-can writes them unpadded lower-case: `< send 205 4 f 0 64 0 >`), `< echo >`.
//!
//! An identifier of exactly 8 hex digits is 29-bit (extended), as python-can and socketcand
//! decide it; standard identifiers are written with exactly 3 digits.

use crate::frame::Frame;

/// The longest message the parser buffers [bytes]. The longest valid one, an 8-byte `send` with
/// 2-digit bytes or a `frame` with a 20-digit second count, is under 80 bytes; anything longer is
/// garbage and is dropped with [`ParseError::TooLong`], so a peer cannot grow our memory.
pub const MAX_MESSAGE_LEN: usize = 256;

/// One protocol message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Message {
    /// `< hi >`: the server's greeting.
    Hi,
    /// `< ok >`: the server accepted the last command.
    Ok,
    /// `< echo >`: liveness check, answered with the same.
    Echo,
    /// `< open NAME >`: join bus NAME.
    Open(String),
    /// `< rawmode >`: switch to raw mode (every frame is delivered).
    Rawmode,
    /// `< bcmmode >`: back to broadcast-manager mode (the hub supports raw mode only).
    Bcmmode,
    /// `< send ID DLC … >`: a frame to put on the bus (`timestamp_us` = 0).
    Send(Frame),
    /// `< frame ID SEC.USEC DATA >`: a frame from the bus, `timestamp_us` = SEC·10⁶ + USEC.
    Frame(Frame),
    /// `< error … >`: the words after `error`, joined by one space.
    Error(String),
    /// A well-formed message with another command word (the hub answers with an error).
    Unknown(String),
}

/// Why some bytes did not make a message. The parser resynchronises at the next `<`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParseError {
    /// Bytes outside `< … >` that are not whitespace (count).
    Garbage(usize),
    /// A message longer than [`MAX_MESSAGE_LEN`] without its closing `>` (bytes dropped).
    TooLong(usize),
    /// A `<` arrived inside an unfinished message; the unfinished part was dropped (bytes).
    Unterminated(usize),
    /// A complete `< … >` whose contents are wrong: what, and the offending text.
    Malformed(String),
}

impl std::fmt::Display for ParseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParseError::Garbage(n) => write!(f, "{n} bytes outside < … > ignored"),
            ParseError::TooLong(n) => {
                write!(
                    f,
                    "message over {MAX_MESSAGE_LEN} bytes without '>': {n} bytes dropped"
                )
            }
            ParseError::Unterminated(n) => write!(f, "'<' inside a message: {n} bytes dropped"),
            ParseError::Malformed(what) => write!(f, "malformed message: {what}"),
        }
    }
}

impl std::error::Error for ParseError {}

/// Streaming parser: push bytes as they arrive, take messages out. Never panics; memory is
/// bounded by [`MAX_MESSAGE_LEN`] plus the bytes of one `push`.
#[derive(Clone, Debug, Default)]
pub struct Parser {
    buf: Vec<u8>,
    pos: usize,
}

impl Parser {
    /// An empty parser.
    pub fn new() -> Parser {
        Parser {
            buf: Vec::with_capacity(1024),
            pos: 0,
        }
    }

    /// Append received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        // Drop consumed bytes before growing, so the buffer stays about one read long.
        if self.pos > 0 {
            self.buf.drain(..self.pos);
            self.pos = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// Bytes buffered and not yet consumed (an unfinished message).
    pub fn buffered(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// The next message or error, or None when more bytes are needed.
    pub fn next_message(&mut self) -> Option<Result<Message, ParseError>> {
        let rest = self.buf.get(self.pos..).unwrap_or(&[]);
        // Skip to the opening '<'; whitespace between messages is normal, other bytes are not.
        let start = match rest.iter().position(|&b| b == b'<') {
            Some(i) => i,
            None => {
                let garbage = rest.iter().filter(|b| !b.is_ascii_whitespace()).count();
                self.pos = self.buf.len();
                return if garbage > 0 {
                    Some(Err(ParseError::Garbage(garbage)))
                } else {
                    None
                };
            }
        };
        if start > 0 {
            let garbage = rest[..start]
                .iter()
                .filter(|b| !b.is_ascii_whitespace())
                .count();
            self.pos += start;
            if garbage > 0 {
                return Some(Err(ParseError::Garbage(garbage)));
            }
        }
        let rest = self.buf.get(self.pos..).unwrap_or(&[]);
        // rest[0] == b'<'. Find the end, or a new '<' that restarts the message.
        let body = rest.get(1..).unwrap_or(&[]);
        for (i, &b) in body.iter().enumerate() {
            if b == b'>' {
                let msg = parse_body(&body[..i]);
                self.pos += i + 2;
                return Some(msg);
            }
            if b == b'<' {
                self.pos += i + 1;
                return Some(Err(ParseError::Unterminated(i + 1)));
            }
            if i + 2 > MAX_MESSAGE_LEN {
                self.pos += i + 1;
                return Some(Err(ParseError::TooLong(i + 1)));
            }
        }
        None
    }
}

fn malformed(what: &str, body: &[u8]) -> ParseError {
    ParseError::Malformed(format!("{what} in \"<{}>\"", String::from_utf8_lossy(body)))
}

fn hex_value(word: &[u8], max_digits: usize) -> Option<u64> {
    if word.is_empty() || word.len() > max_digits {
        return None;
    }
    let mut v: u64 = 0;
    for &c in word {
        let d = (c as char).to_digit(16)?;
        v = (v << 4) | u64::from(d);
    }
    Some(v)
}

fn dec_value(word: &[u8], max_digits: usize) -> Option<u64> {
    if word.is_empty() || word.len() > max_digits {
        return None;
    }
    let mut v: u64 = 0;
    for &c in word {
        let d = (c as char).to_digit(10)?;
        v = v.checked_mul(10)?.checked_add(u64::from(d))?;
    }
    Some(v)
}

/// Parse an identifier word: 8 digits → extended (≤ 0x1FFFFFFF), 1–7 digits → standard (≤ 0x7FF).
fn parse_id(word: &[u8]) -> Option<(u32, bool)> {
    let v = hex_value(word, 8)?;
    if word.len() == 8 {
        (v <= 0x1FFF_FFFF).then_some((v as u32, true))
    } else {
        (v <= 0x7FF).then_some((v as u32, false))
    }
}

fn parse_body(body: &[u8]) -> Result<Message, ParseError> {
    let mut words = body
        .split(|b| b.is_ascii_whitespace())
        .filter(|w| !w.is_empty());
    let cmd = match words.next() {
        Some(c) => c,
        None => return Err(malformed("empty message", body)),
    };
    let args: Vec<&[u8]> = words.collect();
    let no_args = |m: Message| {
        if args.is_empty() {
            Ok(m)
        } else {
            Err(malformed("unexpected arguments", body))
        }
    };
    match cmd {
        b"hi" => no_args(Message::Hi),
        b"ok" => no_args(Message::Ok),
        b"echo" => no_args(Message::Echo),
        b"rawmode" => no_args(Message::Rawmode),
        b"bcmmode" => no_args(Message::Bcmmode),
        b"open" => match args.as_slice() {
            [name] if name.len() <= 64 && name.iter().all(|b| b.is_ascii_graphic()) => {
                Ok(Message::Open(String::from_utf8_lossy(name).into_owned()))
            }
            _ => Err(malformed(
                "open needs one bus name (1–64 printable characters)",
                body,
            )),
        },
        b"send" => parse_send(&args, body).map(Message::Send),
        b"frame" => parse_frame(&args, body).map(Message::Frame),
        b"error" => {
            let words: Vec<String> = args
                .iter()
                .map(|w| String::from_utf8_lossy(w).into_owned())
                .collect();
            Ok(Message::Error(words.join(" ")))
        }
        other
            if other
                .iter()
                .all(|b| b.is_ascii_alphanumeric() || *b == b'_') =>
        {
            Ok(Message::Unknown(
                String::from_utf8_lossy(other).into_owned(),
            ))
        }
        _ => Err(malformed("command word is not alphanumeric", body)),
    }
}

fn parse_send(args: &[&[u8]], body: &[u8]) -> Result<Frame, ParseError> {
    let (id_w, dlc_w, bytes) = match args {
        [id, dlc, bytes @ ..] => (*id, *dlc, bytes),
        _ => return Err(malformed("send needs ID DLC [bytes]", body)),
    };
    let (id, extended) = parse_id(id_w).ok_or_else(|| {
        malformed(
            "send id: 1–3 hex digits ≤ 7FF (standard) or 8 digits ≤ 1FFFFFFF (extended)",
            body,
        )
    })?;
    let dlc = hex_value(dlc_w, 2)
        .filter(|d| *d <= 8)
        .ok_or_else(|| malformed("send dlc: allowed 0–8", body))?;
    if bytes.len() as u64 != dlc {
        return Err(malformed(
            "send: number of data bytes differs from dlc",
            body,
        ));
    }
    let mut data = [0u8; 8];
    for (slot, w) in data.iter_mut().zip(bytes.iter()) {
        *slot =
            hex_value(w, 2).ok_or_else(|| malformed("send data byte: 1–2 hex digits", body))? as u8;
    }
    Ok(Frame {
        id,
        extended,
        rtr: false,
        len: dlc as u8,
        data,
        timestamp_us: 0,
    })
}

fn parse_frame(args: &[&[u8]], body: &[u8]) -> Result<Frame, ParseError> {
    let (id_w, ts_w, data_w): (&[u8], &[u8], &[u8]) = match args {
        [id, ts] => (id, ts, b""),
        [id, ts, data] => (id, ts, data),
        _ => return Err(malformed("frame needs ID SEC.USEC [DATA]", body)),
    };
    let (id, extended) = parse_id(id_w).ok_or_else(|| {
        malformed(
            "frame id: 1–3 hex digits ≤ 7FF (standard) or 8 digits ≤ 1FFFFFFF (extended)",
            body,
        )
    })?;
    let bad_ts = || {
        malformed(
            "frame timestamp: SEC.USEC with 1–20 and 1–6 decimal digits",
            body,
        )
    };
    let dot = ts_w.iter().position(|&b| b == b'.').ok_or_else(bad_ts)?;
    let sec = dec_value(&ts_w[..dot], 20).ok_or_else(bad_ts)?;
    let frac = &ts_w[dot + 1..];
    let mut usec = dec_value(frac, 6).ok_or_else(bad_ts)?;
    for _ in frac.len()..6 {
        usec *= 10;
    }
    if data_w.len() % 2 != 0 || data_w.len() > 16 {
        return Err(malformed(
            "frame data: an even number of hex digits, at most 16",
            body,
        ));
    }
    let mut data = [0u8; 8];
    for (slot, pair) in data.iter_mut().zip(data_w.chunks(2)) {
        *slot =
            hex_value(pair, 2).ok_or_else(|| malformed("frame data: hex digits only", body))? as u8;
    }
    Ok(Frame {
        id,
        extended,
        rtr: false,
        len: (data_w.len() / 2) as u8,
        data,
        timestamp_us: sec.saturating_mul(1_000_000).saturating_add(usec),
    })
}

const HEX: &[u8; 16] = b"0123456789ABCDEF";

fn push_hex_u32(out: &mut Vec<u8>, v: u32, digits: u32) {
    for i in (0..digits).rev() {
        out.push(HEX[((v >> (4 * i)) & 0xF) as usize]);
    }
}

fn push_id(out: &mut Vec<u8>, frame: &Frame) {
    if frame.extended {
        push_hex_u32(out, frame.id & 0x1FFF_FFFF, 8);
    } else {
        push_hex_u32(out, frame.id & 0x7FF, 3);
    }
}

/// `< hi >`
pub const HI: &[u8] = b"< hi >";
/// `< ok >`
pub const OK: &[u8] = b"< ok >";
/// `< echo >`
pub const ECHO: &[u8] = b"< echo >";
/// `< rawmode >`
pub const RAWMODE: &[u8] = b"< rawmode >";

/// Append `< open NAME >`.
pub fn format_open(out: &mut Vec<u8>, name: &str) {
    out.extend_from_slice(b"< open ");
    out.extend_from_slice(name.as_bytes());
    out.extend_from_slice(b" >");
}

/// Append `< send ID DLC b0 … >` (3- or 8-digit id, 2-digit upper-case bytes). The frame must be
/// valid ([`Frame::validate`]); fields out of range are masked, never a panic.
pub fn format_send(out: &mut Vec<u8>, frame: &Frame) {
    out.extend_from_slice(b"< send ");
    push_id(out, frame);
    out.push(b' ');
    let n = frame.len.min(8);
    out.push(HEX[usize::from(n)]);
    for &b in &frame.data[..usize::from(n)] {
        out.push(b' ');
        push_hex_u32(out, u32::from(b), 2);
    }
    out.extend_from_slice(b" >");
}

/// Append `< frame ID SEC.USEC DATA >` with the time stamp `t_us` [µs]; an empty frame gets two
/// spaces before `>` (python-can splits the message at spaces and expects a DATA field).
pub fn format_frame(out: &mut Vec<u8>, frame: &Frame, t_us: u64) {
    out.extend_from_slice(b"< frame ");
    push_id(out, frame);
    out.push(b' ');
    let sec = t_us / 1_000_000;
    let usec = t_us % 1_000_000;
    // `write!` into a Vec never fails.
    let _ = std::io::Write::write_fmt(out, format_args!("{sec}.{usec:06} "));
    for &b in frame.payload() {
        push_hex_u32(out, u32::from(b), 2);
    }
    out.extend_from_slice(b" >");
}

/// Append `< error TEXT >`.
pub fn format_error(out: &mut Vec<u8>, text: &str) {
    out.extend_from_slice(b"< error ");
    // Angle brackets would end the message early; replace them.
    out.extend(
        text.bytes()
            .map(|b| if b == b'<' || b == b'>' { b'_' } else { b }),
    );
    out.extend_from_slice(b" >");
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(p: &mut Parser) -> Vec<Result<Message, ParseError>> {
        let mut v = Vec::new();
        while let Some(m) = p.next_message() {
            v.push(m);
        }
        v
    }

    #[test]
    fn python_can_send_forms() {
        let mut p = Parser::new();
        p.push(b"< send 205 4 f 0 64 0 >< send 080 0  >< send 1ABCDEF0 8 1 2 3 4 5 6 7 ff >");
        let v = all(&mut p);
        assert_eq!(
            v[0],
            Ok(Message::Send(
                Frame::new(0x205, &[0xF, 0, 0x64, 0]).unwrap()
            ))
        );
        assert_eq!(v[1], Ok(Message::Send(Frame::new(0x080, &[]).unwrap())));
        assert_eq!(
            v[2],
            Ok(Message::Send(
                Frame::new_extended(0x1ABCDEF0, &[1, 2, 3, 4, 5, 6, 7, 0xFF]).unwrap()
            ))
        );
        assert_eq!(v.len(), 3);
    }

    #[test]
    fn byte_exact_formats() {
        let mut out = Vec::new();
        format_frame(&mut out, &Frame::new(0x080, &[]).unwrap(), 12_000_000);
        assert_eq!(out, b"< frame 080 12.000000  >");
        out.clear();
        format_frame(
            &mut out,
            &Frame::new(0x181, &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap(),
            1_700_000_000_123_456,
        );
        assert_eq!(out, b"< frame 181 1700000000.123456 DEADBEEF >");
        out.clear();
        format_frame(&mut out, &Frame::new_extended(0x1F, &[1]).unwrap(), 5);
        assert_eq!(out, b"< frame 0000001F 0.000005 01 >");
        out.clear();
        format_send(&mut out, &Frame::new(0x5, &[0xA, 0xFF]).unwrap());
        assert_eq!(out, b"< send 005 2 0A FF >");
        out.clear();
        format_send(&mut out, &Frame::new(0x080, &[]).unwrap());
        assert_eq!(out, b"< send 080 0 >");
        out.clear();
        format_open(&mut out, "vcan0");
        assert_eq!(out, b"< open vcan0 >");
        out.clear();
        format_error(&mut out, "no <such> command");
        assert_eq!(out, b"< error no _such_ command >");
    }

    #[test]
    fn frame_messages_parse_with_timestamps() {
        let mut p = Parser::new();
        p.push(b"< frame 080 12.000000  >< frame 181 1.5 DEADBEEF >");
        let v = all(&mut p);
        let mut f = Frame::new(0x080, &[]).unwrap();
        f.timestamp_us = 12_000_000;
        assert_eq!(v[0], Ok(Message::Frame(f)));
        let mut f = Frame::new(0x181, &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap();
        f.timestamp_us = 1_500_000;
        assert_eq!(v[1], Ok(Message::Frame(f)));
    }

    #[test]
    fn split_anywhere_gives_the_same_messages() {
        let stream: &[u8] =
            b"< hi >< ok > < frame 7FF 3.000001 0102 >\n< echo >< error bad thing >";
        let mut whole = Parser::new();
        whole.push(stream);
        let expect = all(&mut whole);
        assert_eq!(expect.len(), 5);
        for cut in 0..stream.len() {
            let mut p = Parser::new();
            p.push(&stream[..cut]);
            let mut got = all(&mut p);
            p.push(&stream[cut..]);
            got.extend(all(&mut p));
            assert_eq!(got, expect, "cut at {cut}");
        }
    }

    #[test]
    fn malformed_and_garbage_resynchronise() {
        let mut p = Parser::new();
        p.push(b"xx< send 800 0 >< send 123 9 >< send 123 2 1 >< frame 12 1.0 ABC >< >< hi >");
        let v = all(&mut p);
        assert_eq!(v[0], Err(ParseError::Garbage(2)));
        for m in &v[1..6] {
            assert!(matches!(m, Err(ParseError::Malformed(_))), "{m:?}");
        }
        assert_eq!(v[6], Ok(Message::Hi));
        // An unterminated message is dropped at the next '<'.
        let mut p = Parser::new();
        p.push(b"< send 123 < ok >");
        assert_eq!(
            all(&mut p),
            vec![Err(ParseError::Unterminated(11)), Ok(Message::Ok)]
        );
        // A message that never ends is bounded.
        let mut p = Parser::new();
        p.push(b"<");
        p.push(&[b'a'; 1000]);
        let v = all(&mut p);
        assert!(matches!(v[0], Err(ParseError::TooLong(_))), "{v:?}");
        assert!(p.buffered() < 1000);
        p.push(b"< ok >");
        assert_eq!(all(&mut p).last(), Some(&Ok(Message::Ok)));
    }

    #[test]
    fn commands() {
        let mut p = Parser::new();
        p.push(b"< open vcan0 >< rawmode >< bcmmode >< echo >< add 1 0 123 >< open >");
        let v = all(&mut p);
        assert_eq!(v[0], Ok(Message::Open("vcan0".into())));
        assert_eq!(v[1], Ok(Message::Rawmode));
        assert_eq!(v[2], Ok(Message::Bcmmode));
        assert_eq!(v[3], Ok(Message::Echo));
        assert_eq!(v[4], Ok(Message::Unknown("add".into())));
        assert!(v[5].is_err());
    }
}
