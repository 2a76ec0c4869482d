//! SDO client for one server (CiA 301 §7.2.4.3): expedited and segmented upload and download,
//! toggle checking, a per-request timeout that sends abort 0x0504_0000, one outstanding request.
//!
//! Sans-I/O and allocation-free: a request returns the frame to send; each response (or the
//! passing of time) returns a [`Step`] with the next frame and, at the end, the outcome. The
//! data of an upload stays in the client's fixed buffer ([`SDO_BUFFER`] bytes) until the next
//! request.

use crate::cob::{self, NodeId};
use crate::frame_of;
use crate::sdo::{AbortCode, Initiate, SdoRequest, SdoResponse, Segment};
use uwml_can_core::Frame;

/// Capacity of a client's transfer buffer [byte]; longer uploads abort with 0x0504_0005.
pub const SDO_BUFFER: usize = 256;

/// Default response timeout [µs] (docs/canopen.md: 100 ms).
pub const DEFAULT_TIMEOUT_US: u64 = 100_000;

/// Who aborted a transfer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AbortOrigin {
    /// The server sent an abort frame.
    Server,
    /// This client aborted (timeout, protocol violation) and sent the abort frame itself.
    Client,
}

/// A failed SDO transfer: the object, the node and the CiA 301 abort code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SdoError {
    /// The server.
    pub node: NodeId,
    /// Object index.
    pub index: u16,
    /// Sub-index.
    pub sub: u8,
    /// Why.
    pub code: AbortCode,
    /// Who aborted.
    pub origin: AbortOrigin,
}

impl core::fmt::Display for SdoError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let who = match self.origin {
            AbortOrigin::Server => "aborted by the drive",
            AbortOrigin::Client => "aborted by the master",
        };
        write!(
            f,
            "SDO 0x{:04X}:{:02X} on node {}: {who}: {}",
            self.index,
            self.sub,
            self.node.get(),
            self.code
        )
    }
}

impl core::error::Error for SdoError {}

/// A request could not be started.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StartError {
    /// A transfer with this server is still outstanding (one at a time, CiA 301).
    Busy,
    /// Download data longer than [`SDO_BUFFER`] bytes, or empty.
    BadLength(usize),
    /// The master has no drive at this index.
    NoSuchDrive(usize),
}

impl core::fmt::Display for StartError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StartError::Busy => write!(f, "an SDO transfer with this node is outstanding"),
            StartError::BadLength(n) => {
                write!(f, "SDO download of {n} bytes: allowed 1–{SDO_BUFFER}")
            }
            StartError::NoSuchDrive(i) => write!(f, "no drive at index {i}"),
        }
    }
}

impl core::error::Error for StartError {}

/// A finished transfer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// Upload complete: `len` bytes are in [`SdoClient::data`].
    Uploaded {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Bytes received.
        len: usize,
    },
    /// Download acknowledged.
    Downloaded {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// Aborted.
    Failed(SdoError),
}

/// What to do after a response or a poll.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Step {
    /// Frame to send (next request, or our abort).
    pub send: Option<Frame>,
    /// The transfer ended.
    pub done: Option<Outcome>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Idle,
    /// Waiting for the initiate-download response.
    DownloadInit,
    /// Waiting for the response to the segment starting at `offset` with toggle `toggle`.
    DownloadSegment {
        offset: usize,
        toggle: bool,
        last: bool,
    },
    /// Waiting for the initiate-upload response.
    UploadInit,
    /// Waiting for an upload segment with toggle `toggle`; `size` as announced.
    UploadSegment {
        toggle: bool,
        size: Option<u32>,
    },
}

/// An SDO client bound to one server node.
#[derive(Clone, Debug)]
pub struct SdoClient {
    node: NodeId,
    phase: Phase,
    index: u16,
    sub: u8,
    buf: [u8; SDO_BUFFER],
    len: usize,
    timeout_us: u64,
    deadline_us: u64,
    segmented: bool,
}

impl SdoClient {
    /// A client for `node` (requests on 0x600 + node, responses on 0x580 + node).
    pub fn new(node: NodeId) -> SdoClient {
        SdoClient {
            node,
            phase: Phase::Idle,
            index: 0,
            sub: 0,
            buf: [0; SDO_BUFFER],
            len: 0,
            timeout_us: DEFAULT_TIMEOUT_US,
            deadline_us: 0,
            segmented: false,
        }
    }

    /// The server.
    pub fn node(&self) -> NodeId {
        self.node
    }

    /// Whether a transfer is outstanding.
    pub fn busy(&self) -> bool {
        self.phase != Phase::Idle
    }

    /// The object of the current (or last) transfer.
    pub fn object(&self) -> (u16, u8) {
        (self.index, self.sub)
    }

    /// Data of the last completed upload (or of the current download).
    pub fn data(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    /// When the outstanding request times out [µs], if any.
    pub fn deadline_us(&self) -> Option<u64> {
        self.busy().then_some(self.deadline_us)
    }

    fn request(&self, r: SdoRequest) -> Frame {
        frame_of(cob::sdo_rx(self.node), &r.encode())
    }

    /// Start reading `index:sub`; `timeout_us` applies to each response. Returns the frame to send.
    pub fn upload(
        &mut self,
        index: u16,
        sub: u8,
        now_us: u64,
        timeout_us: u64,
    ) -> Result<Frame, StartError> {
        if self.busy() {
            return Err(StartError::Busy);
        }
        self.begin(index, sub, now_us, timeout_us);
        self.len = 0;
        self.phase = Phase::UploadInit;
        Ok(self.request(SdoRequest::InitiateUpload { index, sub }))
    }

    /// Start writing `data` (1–[`SDO_BUFFER`] bytes) to `index:sub`: expedited up to 4 bytes,
    /// segmented above. Returns the frame to send.
    pub fn download(
        &mut self,
        index: u16,
        sub: u8,
        data: &[u8],
        now_us: u64,
        timeout_us: u64,
    ) -> Result<Frame, StartError> {
        if self.busy() {
            return Err(StartError::Busy);
        }
        if data.is_empty() || data.len() > SDO_BUFFER {
            return Err(StartError::BadLength(data.len()));
        }
        self.begin(index, sub, now_us, timeout_us);
        self.buf[..data.len()].copy_from_slice(data);
        self.len = data.len();
        self.phase = Phase::DownloadInit;
        let init = Initiate::expedited(data).unwrap_or(Initiate::Segmented {
            size: Some(data.len() as u32),
        });
        self.segmented = matches!(init, Initiate::Segmented { .. });
        Ok(self.request(SdoRequest::InitiateDownload { index, sub, init }))
    }

    /// Start writing `data` segmented even when it would fit an expedited transfer (some
    /// servers require it for domain objects; also used by tests).
    pub fn download_segmented(
        &mut self,
        index: u16,
        sub: u8,
        data: &[u8],
        now_us: u64,
        timeout_us: u64,
    ) -> Result<Frame, StartError> {
        if self.busy() {
            return Err(StartError::Busy);
        }
        if data.is_empty() || data.len() > SDO_BUFFER {
            return Err(StartError::BadLength(data.len()));
        }
        self.begin(index, sub, now_us, timeout_us);
        self.buf[..data.len()].copy_from_slice(data);
        self.len = data.len();
        self.phase = Phase::DownloadInit;
        let init = Initiate::Segmented {
            size: Some(data.len() as u32),
        };
        self.segmented = true;
        Ok(self.request(SdoRequest::InitiateDownload { index, sub, init }))
    }

    fn begin(&mut self, index: u16, sub: u8, now_us: u64, timeout_us: u64) {
        self.index = index;
        self.sub = sub;
        self.timeout_us = timeout_us;
        self.deadline_us = now_us.saturating_add(timeout_us);
    }

    /// Abort the outstanding transfer with `code` (e.g. on shutdown). Returns the abort frame.
    pub fn abort(&mut self, code: AbortCode) -> Step {
        if !self.busy() {
            return Step::default();
        }
        self.fail_local(code)
    }

    fn fail_local(&mut self, code: AbortCode) -> Step {
        self.phase = Phase::Idle;
        let send = self.request(SdoRequest::Abort {
            index: self.index,
            sub: self.sub,
            code,
        });
        Step {
            send: Some(send),
            done: Some(Outcome::Failed(self.error(code, AbortOrigin::Client))),
        }
    }

    fn error(&self, code: AbortCode, origin: AbortOrigin) -> SdoError {
        SdoError {
            node: self.node,
            index: self.index,
            sub: self.sub,
            code,
            origin,
        }
    }

    /// Check the timeout. At the deadline the client sends abort 0x0504_0000 and fails.
    pub fn poll(&mut self, now_us: u64) -> Step {
        if self.busy() && now_us >= self.deadline_us {
            return self.fail_local(AbortCode::Timeout);
        }
        Step::default()
    }

    /// Handle a frame on 0x580 + node (other frames are ignored). Never panics.
    pub fn on_frame(&mut self, frame: &Frame, now_us: u64) -> Step {
        if frame.id != cob::sdo_tx(self.node) || frame.extended || frame.rtr {
            return Step::default();
        }
        if !self.busy() {
            // A late response to a transfer that already ended (e.g. after our timeout abort).
            return Step::default();
        }
        let resp = match SdoResponse::decode(frame.payload()) {
            Ok(r) => r,
            Err(_) => return self.fail_local(AbortCode::InvalidCommand),
        };
        if let SdoResponse::Abort { index, sub, code } = resp {
            // The server's abort names the object; keep ours when it disagrees (we know what
            // we asked for) but report its code verbatim.
            let _ = (index, sub);
            self.phase = Phase::Idle;
            return Step {
                send: None,
                done: Some(Outcome::Failed(self.error(code, AbortOrigin::Server))),
            };
        }
        self.deadline_us = now_us.saturating_add(self.timeout_us);
        match (self.phase, resp) {
            (Phase::DownloadInit, SdoResponse::InitiateDownload { index, sub }) => {
                if (index, sub) != (self.index, self.sub) {
                    return self.fail_local(AbortCode::ParameterIncompatibility);
                }
                if !self.segmented {
                    self.phase = Phase::Idle;
                    return Step {
                        send: None,
                        done: Some(Outcome::Downloaded { index, sub }),
                    };
                }
                self.send_segment(0, false)
            }
            (
                Phase::DownloadSegment {
                    offset,
                    toggle,
                    last,
                },
                SdoResponse::DownloadSegment { toggle: t },
            ) => {
                if t != toggle {
                    return self.fail_local(AbortCode::ToggleBit);
                }
                if last {
                    self.phase = Phase::Idle;
                    return Step {
                        send: None,
                        done: Some(Outcome::Downloaded {
                            index: self.index,
                            sub: self.sub,
                        }),
                    };
                }
                self.send_segment(offset + 7, !toggle)
            }
            (Phase::UploadInit, SdoResponse::InitiateUpload { index, sub, init }) => {
                if (index, sub) != (self.index, self.sub) {
                    return self.fail_local(AbortCode::ParameterIncompatibility);
                }
                match init {
                    Initiate::Expedited { data, len, .. } => {
                        let n = usize::from(len.clamp(1, 4));
                        self.buf[..n].copy_from_slice(&data[..n]);
                        self.len = n;
                        self.phase = Phase::Idle;
                        Step {
                            send: None,
                            done: Some(Outcome::Uploaded { index, sub, len: n }),
                        }
                    }
                    Initiate::Segmented { size } => {
                        if size.is_some_and(|s| s as usize > SDO_BUFFER) {
                            return self.fail_local(AbortCode::OutOfMemory);
                        }
                        self.len = 0;
                        self.phase = Phase::UploadSegment {
                            toggle: false,
                            size,
                        };
                        Step {
                            send: Some(self.request(SdoRequest::UploadSegment { toggle: false })),
                            done: None,
                        }
                    }
                }
            }
            (Phase::UploadSegment { toggle, size }, SdoResponse::UploadSegment(seg)) => {
                if seg.toggle != toggle {
                    return self.fail_local(AbortCode::ToggleBit);
                }
                let bytes = seg.bytes();
                if self.len + bytes.len() > SDO_BUFFER {
                    return self.fail_local(AbortCode::OutOfMemory);
                }
                if size.is_some_and(|s| (self.len + bytes.len()) as u64 > u64::from(s)) {
                    return self.fail_local(AbortCode::LengthTooHigh);
                }
                self.buf[self.len..self.len + bytes.len()].copy_from_slice(bytes);
                self.len += bytes.len();
                if seg.last {
                    if size.is_some_and(|s| (self.len as u64) < u64::from(s)) {
                        return self.fail_local(AbortCode::LengthTooLow);
                    }
                    self.phase = Phase::Idle;
                    return Step {
                        send: None,
                        done: Some(Outcome::Uploaded {
                            index: self.index,
                            sub: self.sub,
                            len: self.len,
                        }),
                    };
                }
                self.phase = Phase::UploadSegment {
                    toggle: !toggle,
                    size,
                };
                Step {
                    send: Some(self.request(SdoRequest::UploadSegment { toggle: !toggle })),
                    done: None,
                }
            }
            // Any other combination is a command specifier this state does not expect.
            _ => self.fail_local(AbortCode::InvalidCommand),
        }
    }

    fn send_segment(&mut self, offset: usize, toggle: bool) -> Step {
        let end = (offset + 7).min(self.len);
        let last = end == self.len;
        let seg = Segment::new(toggle, &self.buf[offset.min(end)..end], last);
        self.phase = Phase::DownloadSegment {
            offset,
            toggle,
            last,
        };
        Step {
            send: Some(self.request(SdoRequest::DownloadSegment(seg))),
            done: None,
        }
    }
}
