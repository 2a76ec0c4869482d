//! The 1 kHz cycle of the master: SYNC (with the late-TPDO rule), TPDO decode into
//! [`Feedback`], RPDO encode of controlword and target torque, and a SYNC producer.

use super::*;

impl Master {
    /// Start cycle k+1: the SYNC frame goes out now (the runtime calls this on its absolute
    /// deadline). Returns the new cycle number.
    ///
    /// Synchronous TPDOs polled after [`Master::finish_cycle`] of cycle k and before this call
    /// are late for k. Without the bus time the master cannot tell a TPDO of SYNC k that
    /// was received before SYNC k+1 but is polled only after this call (still queued in the
    /// caller's receive path) from one of SYNC k+1: use [`Master::on_sync_stamped`] for that.
    pub fn on_sync(&mut self, now_us: u64, out: &mut Actions) -> u64 {
        self.sync_inner(now_us, None, out)
    }

    /// [`Master::on_sync`] with the bus clock's reading when the SYNC is handed to the bus
    /// (`bus_now_us` [µs], the clock of received frames' `timestamp_us`, e.g.
    /// `uwml_can::CanBus::now_us()` read just before sending `out.frames`; on a bus that models
    /// the wire, when the SYNC starts on it). A synchronous TPDO whose `timestamp_us` is not
    /// later (an answer needs at least the SYNC's and its own frame time) was sampled at an
    /// earlier SYNC: it is late for that
    /// cycle ([`Master::late_tpdos`]) and never completes this one, so
    /// [`Master::feedback_complete`] needs frames received after this SYNC was sent. Frames with
    /// `timestamp_us` = 0 (no time stamp) count by arrival as with [`Master::on_sync`].
    pub fn on_sync_stamped(&mut self, now_us: u64, bus_now_us: u64, out: &mut Actions) -> u64 {
        self.sync_inner(now_us, Some(bus_now_us), out)
    }

    fn sync_inner(&mut self, now_us: u64, bus_now_us: Option<u64>, out: &mut Actions) -> u64 {
        self.cycle += 1;
        self.sync_us = now_us;
        self.sync_bus_us = bus_now_us;
        for d in self.drives.iter_mut().flatten() {
            d.fb.sync_tpdos_this_cycle = 0;
            d.cycle_closed = false;
        }
        send(out, frame_of(cob::SYNC, &[]));
        self.cycle
    }

    /// Whether every drive's synchronous TPDOs of the current SYNC arrived in time (late ones of
    /// earlier SYNCs never count, see [`Master::on_sync_stamped`]).
    pub fn feedback_complete(&self) -> bool {
        self.drives
            .iter()
            .flatten()
            .all(|d| d.fb.sync_tpdos_this_cycle & d.sync_tpdo_mask == d.sync_tpdo_mask)
    }

    /// End the cycle (its deadline): count missed feedback (against the tolerance N; once per
    /// SYNC) and encode RPDOs —
    /// controlword from each drive's 402 controller and the target torque from `torque_nm[i]`
    /// (joint N·m; 0 is sent unless the drive is operation enabled). Drives that were not sent
    /// NMT start get no RPDO.
    pub fn finish_cycle(&mut self, torque_nm: &[f64], out: &mut Actions) {
        let n_tol = self.cfg.missed_cycle_tolerance;
        for (i, d) in self.drives.iter_mut().enumerate() {
            let Some(d) = d.as_mut() else { continue };
            let node = d.cfg.node;
            // A second call for the same SYNC (e.g. a shutdown's last RPDO) is no new cycle.
            let closing = !d.cycle_closed;
            d.cycle_closed = true;
            if closing && d.started && d.sync_tpdo_mask != 0 {
                if d.fb.sync_tpdos_this_cycle & d.sync_tpdo_mask == d.sync_tpdo_mask {
                    d.missed = 0;
                    d.lost_reported = false;
                } else {
                    d.missed = d.missed.saturating_add(1);
                    if d.missed > n_tol && !d.lost_reported {
                        d.lost_reported = true;
                        emit(
                            out,
                            Event::LostFeedback {
                                node,
                                missed: d.missed,
                            },
                        );
                    }
                }
            }
            let cw = d.ctl.controlword();
            let want = torque_nm.get(i).copied().unwrap_or(0.0);
            d.torque = if d.ctl.torque_allowed() {
                d.cfg.scaling.torque_command(want)
            } else {
                TorqueCommand {
                    permille: 0,
                    ..d.cfg.scaling.torque_command(want)
                }
            };
            if !d.started {
                continue;
            }
            for (k, spec) in d.cfg.layout.rpdo.iter().enumerate() {
                if !spec.enabled {
                    continue;
                }
                let mut values = [0u64; pdo::MAX_ENTRIES];
                for (v, e) in values.iter_mut().zip(spec.mapping.entries()) {
                    *v = match e.index {
                        obj::CONTROLWORD => u64::from(cw),
                        obj::TARGET_TORQUE => u64::from(d.torque.permille as u16),
                        _ => 0,
                    };
                }
                let n = spec.mapping.entries().len();
                if let Ok((data, len)) = spec.mapping.pack(&values[..n]) {
                    let id = spec.cob_id_for(PdoDir::Rpdo, k as u8 + 1, node);
                    send(out, frame_of(id, &data[..usize::from(len)]));
                }
            }
        }
    }
}

/// A SYNC producer on a fixed period for callers without their own scheduler (the runtime
/// schedules [`Master::on_sync`] on absolute deadlines itself): `due` says when the next SYNC
/// is owed, keeping the grid (no drift) and skipping whole periods after a stall.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SyncProducer {
    period_us: u64,
    next_us: u64,
    skipped: u64,
}

impl SyncProducer {
    /// First SYNC at `start_us`, then every `period_us` (≥ 1).
    pub fn new(period_us: u64, start_us: u64) -> SyncProducer {
        SyncProducer {
            period_us: period_us.max(1),
            next_us: start_us,
            skipped: 0,
        }
    }

    /// Whether a SYNC is due at `now_us`; when it is, the next one is scheduled one period on
    /// the grid (periods missed entirely are counted in [`SyncProducer::skipped`], not sent).
    pub fn due(&mut self, now_us: u64) -> bool {
        if now_us < self.next_us {
            return false;
        }
        let late = (now_us - self.next_us) / self.period_us;
        self.skipped += late;
        self.next_us += (late + 1) * self.period_us;
        true
    }

    /// When the next SYNC is due [µs].
    pub fn next_us(&self) -> u64 {
        self.next_us
    }

    /// Periods skipped because the caller came too late.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

pub(super) fn sync_mask(c: &DriveConfig) -> u8 {
    let mut m = 0u8;
    for (k, s) in c.layout.tpdo.iter().enumerate() {
        if s.enabled && (1..=240).contains(&s.transmission_type) {
            m |= 1 << k;
        }
    }
    m
}

pub(super) fn decode_tpdo(
    d: &mut Drive,
    k: usize,
    f: &Frame,
    now_us: u64,
    cycle: u64,
    sync_bus_us: Option<u64>,
    out: &mut Actions,
) {
    let spec = &d.cfg.layout.tpdo[k];
    let mut values = [0u64; pdo::MAX_ENTRIES];
    if spec.mapping.unpack(f.payload(), &mut values).is_err() {
        return; // short PDO: ignored (counts as missing)
    }
    let node = d.cfg.node;
    for (e, v) in spec.mapping.entries().iter().zip(values) {
        let s = pdo::sign_extend(v, e.bits);
        match e.index {
            obj::POSITION_ACTUAL => {
                d.fb.position_counts = s as i32;
                d.fb.position_rad = d.cfg.scaling.position_rad(s as i32);
            }
            obj::VELOCITY_ACTUAL => {
                d.fb.velocity_counts_s = s as i32;
                // The velocity sensor may differ from the position's (DriveConfig).
                d.fb.velocity_rad_s = d.cfg.velocity_rad_s(s as i32);
            }
            obj::TORQUE_ACTUAL => {
                d.fb.torque_actual_permille = s as i16;
                d.fb.torque_actual_nm = d.cfg.scaling.torque_nm(s as i16);
            }
            obj::STATUSWORD => {
                d.fb.statusword = v as u16;
                d.ctl.on_statusword(v as u16, |e| {
                    out.events.push(Event::Ds402 { node, event: e });
                });
            }
            _ => {}
        }
    }
    if d.sync_tpdo_mask & (1 << k) != 0 {
        // A synchronous TPDO belongs to the SYNC it was sampled at: received before the current
        // SYNC went out → the previous one; polled after this cycle's deadline → this one, late.
        let before_sync = sync_bus_us.is_some_and(|t| f.timestamp_us != 0 && f.timestamp_us <= t);
        d.fb.sync_cycle = if before_sync {
            cycle.saturating_sub(1)
        } else {
            cycle
        };
        d.fb.rx_us = now_us;
        if before_sync || d.cycle_closed {
            d.late_tpdos = d.late_tpdos.saturating_add(1);
        } else {
            d.fb.sync_tpdos_this_cycle |= 1 << k;
        }
    }
}
