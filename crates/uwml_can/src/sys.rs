//! The one unsafe corner of the crate: poll(2) over raw descriptors, for the socketcand client's
//! deadlines and the hub's event loop (std has no poll; an async runtime would be far larger).

use std::io;
use std::os::fd::RawFd;
use std::time::Duration;

/// Readable.
pub const POLLIN: i16 = libc::POLLIN;
/// Writable.
pub const POLLOUT: i16 = libc::POLLOUT;
/// Hang-up or error (always reported).
pub const POLLHUPERR: i16 = libc::POLLHUP | libc::POLLERR | libc::POLLNVAL;

/// One descriptor to wait on, and what happened to it.
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct PollFd(libc::pollfd);

impl PollFd {
    /// Wait for `events` (POLLIN / POLLOUT) on `fd`.
    pub fn new(fd: RawFd, events: i16) -> PollFd {
        PollFd(libc::pollfd {
            fd,
            events,
            revents: 0,
        })
    }
    /// The events that happened.
    pub fn revents(&self) -> i16 {
        self.0.revents
    }
}

/// Wait until one of `fds` is ready or `timeout` passes (None: forever). Returns the number of
/// ready descriptors (0 on timeout). EINTR counts as a timeout with nothing ready, so a signal
/// wakes the caller to check its flags. Resolution is 1 ns (ppoll).
pub fn poll(fds: &mut [PollFd], timeout: Option<Duration>) -> io::Result<usize> {
    let ts = timeout.map(|d| libc::timespec {
        tv_sec: d.as_secs().min(i64::MAX as u64 / 2) as libc::time_t,
        tv_nsec: d.subsec_nanos() as libc::c_long,
    });
    let ts_ptr = ts
        .as_ref()
        .map_or(std::ptr::null(), |t| t as *const libc::timespec);
    // SAFETY: PollFd is repr(transparent) over libc::pollfd, so the slice is a valid array of
    // `fds.len()` pollfd structs for the duration of the call; ts_ptr is null or points to a
    // timespec that outlives the call; a null sigmask leaves the signal mask unchanged.
    let n = unsafe {
        libc::ppoll(
            fds.as_mut_ptr().cast::<libc::pollfd>(),
            fds.len() as libc::nfds_t,
            ts_ptr,
            std::ptr::null(),
        )
    };
    if n < 0 {
        let e = io::Error::last_os_error();
        if e.kind() == io::ErrorKind::Interrupted {
            for f in fds.iter_mut() {
                f.0.revents = 0;
            }
            return Ok(0);
        }
        return Err(e);
    }
    Ok(n as usize)
}

/// Whether this kernel can create a raw CAN socket: Ok, or the OS error (typically
/// EAFNOSUPPORT, "Address family not supported by protocol", without CAN support).
pub fn af_can_socket_probe() -> io::Result<()> {
    // SAFETY: socket(2) takes plain integers; a returned descriptor is closed at once.
    let fd = unsafe { libc::socket(libc::AF_CAN, libc::SOCK_RAW, libc::CAN_RAW) };
    if fd < 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: fd is a descriptor we own and use nowhere else.
    unsafe { libc::close(fd) };
    Ok(())
}
