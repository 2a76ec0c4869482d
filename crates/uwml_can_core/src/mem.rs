//! `mem://NAME`: an in-process CAN bus for lock-step tests of the master and simulated drives.
//!
//! Every handle opened with the same name in the process joins the same bus. A frame sent by one
//! handle is delivered to every other handle open at that moment (no echo), in one total order:
//! sends are serialised by the bus's lock, so all receivers see the same sequence.
//!
//! Time is virtual and deterministic: the bus has a clock (`now_us`, starts at 0) that only
//! [`MemBus::set_time_us`] / [`MemBus::advance_us`] move, and a wire model: a frame starts when the
//! wire is free (`max(now, end of the previous frame)`) and occupies it for its worst-case stuffed
//! bit time ([`crate::timing::frame_time_ns`]); its `timestamp_us` is the end of that time, when a
//! real receiver would get it. Nothing reads the wall clock except a blocking receive's deadline.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, OnceLock, Weak};
use std::time::Instant;

use crate::bus::{BusError, BusStats, CanBus};
use crate::frame::Frame;
use crate::timing::{frame_time_ns, DEFAULT_BITRATE};

/// Frames a handle's receive queue holds before further frames are dropped (and reported as
/// [`BusError::Overrun`]); a real controller's queue is much smaller, this only bounds memory.
pub const DEFAULT_QUEUE_CAPACITY: usize = 1 << 16;

struct Endpoint {
    queue: VecDeque<Frame>,
    /// Dropped since the last Overrun report.
    pending_dropped: u64,
    dropped_total: u64,
}

struct State {
    now_ns: u64,
    wire_free_ns: u64,
    bitrate: u32,
    capacity: usize,
    next_id: u64,
    endpoints: HashMap<u64, Endpoint>,
    /// Frames sent on this bus, all handles.
    sent: u64,
}

struct Shared {
    state: Mutex<State>,
    arrived: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic in another test thread must not take the bus down with it.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

fn registry() -> &'static Mutex<HashMap<String, Weak<Shared>>> {
    static REG: OnceLock<Mutex<HashMap<String, Weak<Shared>>>> = OnceLock::new();
    REG.get_or_init(|| Mutex::new(HashMap::new()))
}

/// A handle on the in-process bus `mem://NAME`.
///
/// The bus exists while a handle is open; when the last one is dropped, the next `open` of the
/// name starts a fresh bus (clock 0). Use distinct names for tests that run in parallel.
pub struct MemBus {
    shared: Arc<Shared>,
    id: u64,
    uri: String,
    stats: BusStats,
}

impl MemBus {
    /// Join (or create) the bus `name`.
    pub fn open(name: &str) -> MemBus {
        let mut reg = registry().lock().unwrap_or_else(|p| p.into_inner());
        reg.retain(|_, w| w.strong_count() > 0);
        let shared = match reg.get(name).and_then(Weak::upgrade) {
            Some(s) => s,
            None => {
                let s = Arc::new(Shared {
                    state: Mutex::new(State {
                        now_ns: 0,
                        wire_free_ns: 0,
                        bitrate: DEFAULT_BITRATE,
                        capacity: DEFAULT_QUEUE_CAPACITY,
                        next_id: 0,
                        endpoints: HashMap::new(),
                        sent: 0,
                    }),
                    arrived: Condvar::new(),
                });
                reg.insert(name.to_string(), Arc::downgrade(&s));
                s
            }
        };
        drop(reg);
        let id = {
            let mut st = shared.lock();
            let id = st.next_id;
            st.next_id += 1;
            st.endpoints.insert(
                id,
                Endpoint {
                    queue: VecDeque::new(),
                    pending_dropped: 0,
                    dropped_total: 0,
                },
            );
            id
        };
        MemBus {
            shared,
            id,
            uri: format!("mem://{name}"),
            stats: BusStats::default(),
        }
    }

    /// Set the bus's virtual clock to `t_us` [µs]. The clock never goes back: an earlier time is
    /// ignored (several lock-step participants may report the same instant).
    pub fn set_time_us(&self, t_us: u64) {
        let mut st = self.shared.lock();
        st.now_ns = st.now_ns.max(t_us.saturating_mul(1000));
    }

    /// Advance the bus's virtual clock by `dt_us` [µs].
    pub fn advance_us(&self, dt_us: u64) {
        let mut st = self.shared.lock();
        st.now_ns = st.now_ns.saturating_add(dt_us.saturating_mul(1000));
    }

    /// The time the wire becomes free after the frames sent so far [µs, rounded up].
    pub fn wire_free_us(&self) -> u64 {
        self.shared.lock().wire_free_ns.div_ceil(1000)
    }

    /// Set the bit rate of the wire model [bit/s]; must be 1 … 1 000 000 (classical CAN).
    pub fn set_bitrate(&self, bitrate: u32) -> Result<(), BusError> {
        if !(1..=1_000_000).contains(&bitrate) {
            return Err(BusError::Unsupported(format!(
                "mem bus bitrate {bitrate} bit/s: allowed 1–1000000"
            )));
        }
        self.shared.lock().bitrate = bitrate;
        Ok(())
    }

    /// Set the capacity of every handle's receive queue [frames], at least 1.
    pub fn set_queue_capacity(&self, frames: usize) {
        self.shared.lock().capacity = frames.max(1);
    }

    /// Frames queued for this handle.
    pub fn pending(&self) -> usize {
        self.shared
            .lock()
            .endpoints
            .get(&self.id)
            .map_or(0, |e| e.queue.len())
    }

    /// Handles currently open on this bus (this one included).
    pub fn handles(&self) -> usize {
        self.shared.lock().endpoints.len()
    }

    /// Frames sent on this bus by all handles.
    pub fn bus_frames(&self) -> u64 {
        self.shared.lock().sent
    }
}

impl CanBus for MemBus {
    fn send_batch(&mut self, frames: &[Frame]) -> Result<(), BusError> {
        // Validate the whole batch first, so a bad frame leaves the bus untouched.
        for f in frames {
            f.validate()?;
        }
        let mut st = self.shared.lock();
        for f in frames {
            let start = st.now_ns.max(st.wire_free_ns);
            let end = start + frame_time_ns(f, st.bitrate);
            st.wire_free_ns = end;
            st.sent += 1;
            let mut g = *f;
            g.timestamp_us = end.div_ceil(1000);
            let cap = st.capacity;
            for (id, ep) in st.endpoints.iter_mut() {
                if *id == self.id {
                    continue;
                }
                if ep.queue.len() >= cap {
                    ep.pending_dropped += 1;
                    ep.dropped_total += 1;
                } else {
                    ep.queue.push_back(g);
                }
            }
        }
        drop(st);
        self.stats.tx_frames += frames.len() as u64;
        self.stats.tx_writes += 1;
        self.shared.arrived.notify_all();
        Ok(())
    }

    fn recv_deadline(&mut self, deadline: Instant) -> Result<Option<Frame>, BusError> {
        let mut st = self.shared.lock();
        loop {
            let ep = st
                .endpoints
                .get_mut(&self.id)
                .ok_or_else(|| BusError::Disconnected("mem bus endpoint vanished".into()))?;
            if ep.pending_dropped > 0 {
                let dropped = ep.pending_dropped;
                ep.pending_dropped = 0;
                self.stats.rx_dropped = ep.dropped_total;
                return Err(BusError::Overrun { dropped });
            }
            if let Some(f) = ep.queue.pop_front() {
                self.stats.rx_frames += 1;
                return Ok(Some(f));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            st = match self.shared.arrived.wait_timeout(st, deadline - now) {
                Ok((g, _)) => g,
                Err(p) => p.into_inner().0,
            };
        }
    }

    fn now_us(&self) -> u64 {
        self.shared.lock().now_ns / 1000
    }

    fn stats(&self) -> BusStats {
        let mut s = self.stats;
        if let Some(ep) = self.shared.lock().endpoints.get(&self.id) {
            s.rx_dropped = ep.dropped_total;
        }
        s
    }

    fn uri(&self) -> &str {
        &self.uri
    }
}

impl Drop for MemBus {
    fn drop(&mut self) {
        self.shared.lock().endpoints.remove(&self.id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn f(id: u32, d: &[u8]) -> Frame {
        Frame::new(id, d).unwrap()
    }

    #[test]
    fn delivers_to_every_other_handle_in_one_order_without_echo() {
        let mut a = MemBus::open("t-order");
        let mut b = MemBus::open("t-order");
        let mut c = MemBus::open("t-order");
        a.send(&f(0x181, &[1])).unwrap();
        b.send_batch(&[f(0x182, &[2]), f(0x183, &[3])]).unwrap();
        c.send(&f(0x184, &[4])).unwrap();
        let drain = |bus: &mut MemBus| {
            let mut v = Vec::new();
            while let Some(fr) = bus.try_recv().unwrap() {
                v.push(fr.id);
            }
            v
        };
        assert_eq!(drain(&mut a), vec![0x182, 0x183, 0x184]);
        assert_eq!(drain(&mut b), vec![0x181, 0x184]);
        assert_eq!(drain(&mut c), vec![0x181, 0x182, 0x183]);
        assert_eq!(a.bus_frames(), 4);
        assert_eq!(b.stats().tx_frames, 2);
        assert_eq!(b.stats().tx_writes, 1);
        assert_eq!(c.stats().rx_frames, 3);
    }

    #[test]
    fn names_are_separate_and_late_joiners_see_only_later_frames() {
        let mut a = MemBus::open("t-sep-1");
        let mut x = MemBus::open("t-sep-2");
        a.send(&f(0x100, &[])).unwrap();
        let mut b = MemBus::open("t-sep-1");
        assert_eq!(x.try_recv().unwrap(), None);
        assert_eq!(b.try_recv().unwrap(), None);
        a.send(&f(0x101, &[])).unwrap();
        assert_eq!(b.try_recv().unwrap().unwrap().id, 0x101);
        assert_eq!(x.try_recv().unwrap(), None);
    }

    #[test]
    fn virtual_time_and_wire_model() {
        let mut a = MemBus::open("t-time");
        let mut b = MemBus::open("t-time");
        assert_eq!(a.now_us(), 0);
        a.set_time_us(1000);
        // SYNC (55 µs) then an 8-byte TPDO (135 µs) queued behind it on the wire.
        a.send(&f(0x080, &[])).unwrap();
        a.send(&f(0x181, &[0; 8])).unwrap();
        assert_eq!(b.try_recv().unwrap().unwrap().timestamp_us, 1055);
        assert_eq!(b.try_recv().unwrap().unwrap().timestamp_us, 1190);
        b.set_time_us(500); // never goes back
        assert_eq!(b.now_us(), 1000);
        b.advance_us(1000);
        assert_eq!(a.now_us(), 2000);
        b.send(&f(0x201, &[0; 4])).unwrap();
        assert_eq!(a.try_recv().unwrap().unwrap().timestamp_us, 2095);
        assert_eq!(a.wire_free_us(), 2095);
    }

    #[test]
    fn invalid_frames_are_refused_whole_batch() {
        let mut a = MemBus::open("t-invalid");
        let mut b = MemBus::open("t-invalid");
        let mut bad = f(0x100, &[]);
        bad.len = 9;
        let e = a.send_batch(&[f(0x100, &[1]), bad]).unwrap_err();
        assert_eq!(e.kind(), crate::BusErrorKind::InvalidFrame);
        assert_eq!(b.try_recv().unwrap(), None);
        let mut bad = f(0x100, &[]);
        bad.id = 0x800;
        assert!(a.send(&bad).is_err());
    }

    #[test]
    fn overflow_is_reported_then_the_queue_continues() {
        let mut a = MemBus::open("t-overflow");
        let mut b = MemBus::open("t-overflow");
        a.set_queue_capacity(2);
        for i in 0..5 {
            a.send(&f(0x100 + i, &[])).unwrap();
        }
        match b.try_recv() {
            Err(BusError::Overrun { dropped: 3 }) => {}
            other => panic!("expected an overrun of 3, got {other:?}"),
        }
        assert_eq!(b.try_recv().unwrap().unwrap().id, 0x100);
        assert_eq!(b.try_recv().unwrap().unwrap().id, 0x101);
        assert_eq!(b.try_recv().unwrap(), None);
        assert_eq!(b.stats().rx_dropped, 3);
    }

    #[test]
    fn blocking_receive_wakes_on_send_and_times_out() {
        let mut a = MemBus::open("t-block");
        let mut b = MemBus::open("t-block");
        let t0 = Instant::now();
        assert_eq!(b.recv_timeout(Duration::from_millis(20)).unwrap(), None);
        assert!(t0.elapsed() >= Duration::from_millis(20));
        let h = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(10));
            a.send(&Frame::new(0x321, &[9]).unwrap()).unwrap();
            a
        });
        let got = b.recv_timeout(Duration::from_secs(10)).unwrap().unwrap();
        assert_eq!(got.id, 0x321);
        drop(h.join().unwrap());
        assert_eq!(b.handles(), 1);
    }
}
