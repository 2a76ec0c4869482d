//! SDO server (CiA 301 §7.2.4): expedited and segmented upload and download, toggle checking,
//! a server-side timeout, and the abort codes of CiA 301.
//!
//! Sans-I/O: requests (8-byte payloads of COB-ID 0x600+n) and the time go in, responses
//! (for COB-ID 0x580+n) come out; the object dictionary is reached through [`OdAccess`], so
//! the drive decides what a write means (PDO remap rules, 402 mode checks, limits).

use uwml_canopen::sdo::AbortCode;

/// The most a segmented download may carry [bytes]: the drive's longest writable entry (a
/// visible string) is far shorter. A larger indicated size is aborted at the initiate
/// (0x06070012), and a transfer without size indication is aborted (0x05040005) once it grows
/// past it, so a client cannot make the drive buffer without bound.
pub const MAX_DOWNLOAD_BYTES: usize = 256;

/// The object dictionary as the SDO server sees it. Errors are CiA 301 abort codes.
pub trait OdAccess {
    /// Read (index, sub-index): its bytes, little-endian.
    fn sdo_read(&mut self, index: u16, sub: u8) -> Result<Vec<u8>, u32>;
    /// Check that (index, sub-index) exists and may be written; called at the start of a
    /// download so a bad target aborts before any segment is sent.
    fn sdo_check_write(&mut self, index: u16, sub: u8) -> Result<(), u32>;
    /// Size in bytes of a fixed-size entry (`None` for strings or an unknown entry); an
    /// expedited download without size indication carries this many of its 4 bytes.
    fn sdo_size(&self, index: u16, sub: u8) -> Option<usize>;
    /// Write (index, sub-index) with `data`.
    fn sdo_write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32>;
}

#[derive(Clone, Debug, PartialEq)]
enum State {
    Idle,
    Download {
        index: u16,
        sub: u8,
        size: Option<usize>,
        buf: Vec<u8>,
        toggle: u8,
        since_us: u64,
    },
    Upload {
        index: u16,
        sub: u8,
        data: Vec<u8>,
        pos: usize,
        toggle: u8,
        since_us: u64,
    },
}

/// The SDO server of one node.
#[derive(Clone, Debug)]
pub struct SdoServer {
    state: State,
    /// A segmented transfer with no segment for this long is aborted (0x05040000) [µs].
    pub timeout_us: u64,
}

impl Default for SdoServer {
    fn default() -> Self {
        SdoServer {
            state: State::Idle,
            timeout_us: 1_000_000,
        }
    }
}

/// An abort frame payload for (index, sub-index) with `code`.
pub fn abort_frame(index: u16, sub: u8, code: u32) -> [u8; 8] {
    let i = index.to_le_bytes();
    let c = code.to_le_bytes();
    [0x80, i[0], i[1], sub, c[0], c[1], c[2], c[3]]
}

fn reply(cmd: u8, index: u16, sub: u8, data: [u8; 4]) -> [u8; 8] {
    let i = index.to_le_bytes();
    [cmd, i[0], i[1], sub, data[0], data[1], data[2], data[3]]
}

impl SdoServer {
    /// Abandon any transfer (NMT reset).
    pub fn reset(&mut self) {
        self.state = State::Idle;
    }

    /// Whether a segmented transfer is in progress.
    pub fn busy(&self) -> bool {
        self.state != State::Idle
    }

    /// Handle one request payload received at `now_us`; the response payload, if any.
    /// Requests of another length than 8 bytes are ignored (CiA 301 SDO frames have DLC 8).
    pub fn on_request(
        &mut self,
        now_us: u64,
        req: &[u8],
        od: &mut dyn OdAccess,
    ) -> Option<[u8; 8]> {
        if req.len() != 8 {
            return None;
        }
        let cmd = req[0];
        let index = u16::from_le_bytes([req[1], req[2]]);
        let sub = req[3];
        match cmd >> 5 {
            // Initiate download.
            1 => {
                self.state = State::Idle;
                let expedited = cmd & 0x02 != 0;
                let size_indicated = cmd & 0x01 != 0;
                if let Err(code) = od.sdo_check_write(index, sub) {
                    return Some(abort_frame(index, sub, code));
                }
                if expedited {
                    let n = if size_indicated {
                        4 - usize::from((cmd >> 2) & 0x03)
                    } else {
                        od.sdo_size(index, sub).unwrap_or(4).min(4)
                    };
                    let r = od.sdo_write(index, sub, &req[4..4 + n]);
                    Some(match r {
                        Ok(()) => reply(0x60, index, sub, [0; 4]),
                        Err(code) => abort_frame(index, sub, code),
                    })
                } else {
                    let size = if size_indicated {
                        Some(u32::from_le_bytes([req[4], req[5], req[6], req[7]]) as usize)
                    } else {
                        None
                    };
                    // Longer than the object (a fixed-size entry) or than any entry: refused now,
                    // not after buffering it.
                    let cap = od.sdo_size(index, sub).unwrap_or(MAX_DOWNLOAD_BYTES);
                    if size.is_some_and(|n| n > cap) {
                        return Some(abort_frame(index, sub, AbortCode::LengthTooHigh.code()));
                    }
                    self.state = State::Download {
                        index,
                        sub,
                        size,
                        buf: Vec::new(),
                        toggle: 0,
                        since_us: now_us,
                    };
                    Some(reply(0x60, index, sub, [0; 4]))
                }
            }
            // Download segment.
            0 => {
                let State::Download {
                    index,
                    sub,
                    size,
                    mut buf,
                    toggle,
                    ..
                } = std::mem::replace(&mut self.state, State::Idle)
                else {
                    return Some(abort_frame(0, 0, AbortCode::InvalidCommand.code()));
                };
                let t = (cmd >> 4) & 1;
                if t != toggle {
                    return Some(abort_frame(index, sub, AbortCode::ToggleBit.code()));
                }
                let n = usize::from((cmd >> 1) & 0x07);
                buf.extend_from_slice(&req[1..8 - n]);
                let last = cmd & 1 != 0;
                if buf.len() > MAX_DOWNLOAD_BYTES {
                    return Some(abort_frame(index, sub, AbortCode::OutOfMemory.code()));
                }
                if let Some(s) = size {
                    if buf.len() > s {
                        return Some(abort_frame(index, sub, AbortCode::LengthTooHigh.code()));
                    }
                    if last && buf.len() < s {
                        return Some(abort_frame(index, sub, AbortCode::LengthTooLow.code()));
                    }
                }
                if last {
                    return Some(match od.sdo_write(index, sub, &buf) {
                        Ok(()) => [0x20 | (t << 4), 0, 0, 0, 0, 0, 0, 0],
                        Err(code) => abort_frame(index, sub, code),
                    });
                }
                self.state = State::Download {
                    index,
                    sub,
                    size,
                    buf,
                    toggle: t ^ 1,
                    since_us: now_us,
                };
                Some([0x20 | (t << 4), 0, 0, 0, 0, 0, 0, 0])
            }
            // Initiate upload.
            2 => {
                self.state = State::Idle;
                match od.sdo_read(index, sub) {
                    Err(code) => Some(abort_frame(index, sub, code)),
                    Ok(data) if data.len() <= 4 && !data.is_empty() => {
                        let n = 4 - data.len() as u8;
                        let mut d = [0u8; 4];
                        d[..data.len()].copy_from_slice(&data);
                        Some(reply(0x43 | (n << 2), index, sub, d))
                    }
                    Ok(data) => {
                        let size = (data.len() as u32).to_le_bytes();
                        self.state = State::Upload {
                            index,
                            sub,
                            data,
                            pos: 0,
                            toggle: 0,
                            since_us: now_us,
                        };
                        Some(reply(0x41, index, sub, size))
                    }
                }
            }
            // Upload segment.
            3 => {
                let State::Upload {
                    index,
                    sub,
                    data,
                    pos,
                    toggle,
                    ..
                } = std::mem::replace(&mut self.state, State::Idle)
                else {
                    return Some(abort_frame(0, 0, AbortCode::InvalidCommand.code()));
                };
                let t = (cmd >> 4) & 1;
                if t != toggle {
                    return Some(abort_frame(index, sub, AbortCode::ToggleBit.code()));
                }
                let chunk = (data.len() - pos).min(7);
                let last = pos + chunk == data.len();
                let n = (7 - chunk) as u8;
                let mut out = [0u8; 8];
                out[0] = (t << 4) | (n << 1) | u8::from(last);
                out[1..1 + chunk].copy_from_slice(&data[pos..pos + chunk]);
                if !last {
                    self.state = State::Upload {
                        index,
                        sub,
                        data,
                        pos: pos + chunk,
                        toggle: t ^ 1,
                        since_us: now_us,
                    };
                }
                Some(out)
            }
            // Abort from the client: drop the transfer silently.
            4 => {
                self.state = State::Idle;
                None
            }
            // Block transfers (5, 6) and reserved (7) are not supported.
            _ => {
                self.state = State::Idle;
                Some(abort_frame(index, sub, AbortCode::InvalidCommand.code()))
            }
        }
    }

    /// Advance time: a stalled segmented transfer is aborted with 0x05040000.
    pub fn poll(&mut self, now_us: u64) -> Option<[u8; 8]> {
        let (index, sub, since) = match &self.state {
            State::Idle => return None,
            State::Download {
                index,
                sub,
                since_us,
                ..
            }
            | State::Upload {
                index,
                sub,
                since_us,
                ..
            } => (*index, *sub, *since_us),
        };
        if now_us.saturating_sub(since) >= self.timeout_us {
            self.state = State::Idle;
            return Some(abort_frame(index, sub, AbortCode::Timeout.code()));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    struct Mock(HashMap<(u16, u8), (Vec<u8>, bool)>);

    impl OdAccess for Mock {
        fn sdo_read(&mut self, i: u16, s: u8) -> Result<Vec<u8>, u32> {
            self.0
                .get(&(i, s))
                .map(|v| v.0.clone())
                .ok_or(AbortCode::NoObject.code())
        }
        fn sdo_check_write(&mut self, i: u16, s: u8) -> Result<(), u32> {
            match self.0.get(&(i, s)) {
                None => Err(AbortCode::NoObject.code()),
                Some((_, false)) => Err(AbortCode::ReadOnly.code()),
                Some(_) => Ok(()),
            }
        }
        fn sdo_size(&self, i: u16, s: u8) -> Option<usize> {
            // As the trait says: `None` for the strings (0x1008, 0x2F01), the size otherwise.
            if i == 0x1008 || i == 0x2F01 {
                return None;
            }
            self.0.get(&(i, s)).map(|v| v.0.len())
        }
        fn sdo_write(&mut self, i: u16, s: u8, d: &[u8]) -> Result<(), u32> {
            self.0.get_mut(&(i, s)).unwrap().0 = d.to_vec();
            Ok(())
        }
    }

    fn mock() -> Mock {
        let mut m = HashMap::new();
        m.insert((0x1008, 0), (b"Elmo Gold Twitter".to_vec(), false));
        m.insert((0x2F01, 0), (b"x".to_vec(), true));
        m.insert((0x1017, 0), (vec![0x64, 0x00], true));
        Mock(m)
    }

    #[test]
    fn expedited_upload_and_download_bytes() {
        let mut s = SdoServer::default();
        let mut od = mock();
        let r = s
            .on_request(0, &[0x40, 0x17, 0x10, 0, 0, 0, 0, 0], &mut od)
            .unwrap();
        assert_eq!(r, [0x4B, 0x17, 0x10, 0, 0x64, 0, 0, 0]);
        let r = s
            .on_request(0, &[0x2B, 0x17, 0x10, 0, 0xE8, 0x03, 0, 0], &mut od)
            .unwrap();
        assert_eq!(r, [0x60, 0x17, 0x10, 0, 0, 0, 0, 0]);
        assert_eq!(od.0[&(0x1017, 0)].0, vec![0xE8, 0x03]);
    }

    #[test]
    fn segmented_upload_with_toggle_and_toggle_error() {
        let mut s = SdoServer::default();
        let mut od = mock();
        let r = s
            .on_request(0, &[0x40, 0x08, 0x10, 0, 0, 0, 0, 0], &mut od)
            .unwrap();
        assert_eq!(r, [0x41, 0x08, 0x10, 0, 17, 0, 0, 0]);
        let r = s
            .on_request(0, &[0x60, 0, 0, 0, 0, 0, 0, 0], &mut od)
            .unwrap();
        assert_eq!(&r, b"\x00Elmo Go");
        let r = s
            .on_request(0, &[0x70, 0, 0, 0, 0, 0, 0, 0], &mut od)
            .unwrap();
        assert_eq!(&r, b"\x10ld Twit");
        // 3 bytes left: n = 4 unused, c = 1 → 0x09.
        let r = s
            .on_request(0, &[0x60, 0, 0, 0, 0, 0, 0, 0], &mut od)
            .unwrap();
        assert_eq!(r, [0x09, b't', b'e', b'r', 0, 0, 0, 0]);
        assert!(!s.busy());
        s.on_request(0, &[0x40, 0x08, 0x10, 0, 0, 0, 0, 0], &mut od)
            .unwrap();
        let r = s
            .on_request(0, &[0x70, 0, 0, 0, 0, 0, 0, 0], &mut od)
            .unwrap();
        assert_eq!(r, abort_frame(0x1008, 0, AbortCode::ToggleBit.code()));
    }

    /// An indicated size beyond the object is aborted at the initiate with 0x06070012 (before:
    /// accepted, and 2 MB buffered before the abort); without a size, the buffer is bounded.
    #[test]
    fn an_oversized_download_is_aborted_at_the_initiate() {
        let mut s = SdoServer::default();
        let mut od = mock();
        let big = (2u32 << 20).to_le_bytes();
        assert_eq!(
            s.on_request(
                0,
                &[0x21, 0x01, 0x2F, 0, big[0], big[1], big[2], big[3]],
                &mut od
            )
            .unwrap(),
            abort_frame(0x2F01, 0, AbortCode::LengthTooHigh.code())
        );
        // No transfer is open after the abort.
        assert_eq!(
            s.on_request(0, b"\x00abcdefg", &mut od).unwrap(),
            abort_frame(0, 0, AbortCode::InvalidCommand.code())
        );
        // Without size indication: aborted as soon as the buffer passes the bound.
        s.on_request(0, &[0x20, 0x01, 0x2F, 0, 0, 0, 0, 0], &mut od)
            .unwrap();
        let mut last = None;
        for k in 0..100u8 {
            let r = s
                .on_request(0, &[(k & 1) << 4, 1, 2, 3, 4, 5, 6, 7], &mut od)
                .unwrap();
            if r[0] == 0x80 {
                last = Some((k, r));
                break;
            }
        }
        let (k, r) = last.expect("aborted");
        assert_eq!(r, abort_frame(0x2F01, 0, AbortCode::OutOfMemory.code()));
        assert_eq!(usize::from(k) * 7, MAX_DOWNLOAD_BYTES / 7 * 7);
    }

    #[test]
    fn segmented_download_size_checks_and_timeout() {
        let mut s = SdoServer::default();
        let mut od = mock();
        assert_eq!(
            s.on_request(0, &[0x21, 0x01, 0x2F, 0, 9, 0, 0, 0], &mut od)
                .unwrap(),
            [0x60, 0x01, 0x2F, 0, 0, 0, 0, 0]
        );
        assert_eq!(
            s.on_request(0, b"\x00left kn", &mut od).unwrap(),
            [0x20, 0, 0, 0, 0, 0, 0, 0]
        );
        // 2 bytes, n = 5, c = 1 → 0x1B.
        assert_eq!(
            s.on_request(0, b"\x1Bee\0\0\0\0\0", &mut od).unwrap(),
            [0x30, 0, 0, 0, 0, 0, 0, 0]
        );
        assert_eq!(od.0[&(0x2F01, 0)].0, b"left knee".to_vec());
        // Declared 3 bytes, sent 7: too long.
        s.on_request(0, &[0x21, 0x01, 0x2F, 0, 3, 0, 0, 0], &mut od)
            .unwrap();
        assert_eq!(
            s.on_request(0, b"\x00abcdefg", &mut od).unwrap(),
            abort_frame(0x2F01, 0, AbortCode::LengthTooHigh.code())
        );
        // Stalled transfer: the server aborts after its timeout.
        s.on_request(100, &[0x21, 0x01, 0x2F, 0, 20, 0, 0, 0], &mut od)
            .unwrap();
        assert_eq!(s.poll(100 + s.timeout_us - 1), None);
        assert_eq!(
            s.poll(100 + s.timeout_us),
            Some(abort_frame(0x2F01, 0, AbortCode::Timeout.code()))
        );
        // Segment without a transfer; block download; read-only target.
        assert_eq!(
            s.on_request(0, &[0x00; 8], &mut od).unwrap(),
            abort_frame(0, 0, AbortCode::InvalidCommand.code())
        );
        assert_eq!(
            s.on_request(0, &[0xC6, 0x01, 0x2F, 0, 0, 0, 0, 0], &mut od)
                .unwrap(),
            abort_frame(0x2F01, 0, AbortCode::InvalidCommand.code())
        );
        assert_eq!(
            s.on_request(0, &[0x2F, 0x08, 0x10, 0, 1, 0, 0, 0], &mut od)
                .unwrap(),
            abort_frame(0x1008, 0, AbortCode::ReadOnly.code())
        );
        assert_eq!(s.on_request(0, &[0x40, 0x08, 0x10], &mut od), None);
    }
}
