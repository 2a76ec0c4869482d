//! The CiA 301 side of the drive: NMT, heartbeat producer and consumers, SYNC (with the
//! SYNC watchdog), RPDO latch and apply, synchronous and event TPDOs, EMCY and the error
//! history (0x1001, 0x1003).

use super::*;

impl Drive {
    pub(super) fn set_nmt(&mut self, s: NmtState) {
        if self.nmt != s {
            self.nmt = s;
            self.events.push(DriveEvent::Nmt {
                t_us: self.now_us,
                state: s,
            });
        }
    }

    pub(super) fn nmt_command(&mut self, cs: u8) {
        match cs {
            0x01 => self.set_nmt(NmtState::Operational),
            0x02 => {
                self.set_nmt(NmtState::Stopped);
                self.comm_error(None);
            }
            0x80 => {
                self.set_nmt(NmtState::PreOperational);
                self.comm_error(None);
            }
            0x81 => {
                let now = self.now_us;
                self.reset_application(now);
            }
            0x82 => {
                self.comm_error(None);
                let now = self.now_us;
                self.reset_communication(now);
            }
            _ => {}
        }
    }

    pub(super) fn rebuild_consumers(&mut self) {
        for i in 0..4 {
            let v = self.od.int(0x1016, i as u8 + 1) as u32;
            self.consumers[i] = Consumer {
                node: ((v >> 16) & 0x7F) as u8,
                time_ms: (v & 0xFFFF) as u16,
                last_us: None,
                timed_out: false,
            };
        }
    }

    pub(super) fn on_heartbeat(&mut self, node: u8, state: u8) {
        for i in 0..4 {
            let c = &mut self.consumers[i];
            // Monitoring starts with the first heartbeat (not the boot-up message, CiA 301).
            if c.time_ms > 0 && c.node == node && state != 0x00 {
                c.last_us = Some(self.now_us);
                if c.timed_out {
                    c.timed_out = false;
                    self.clear_error(emcy::HEARTBEAT);
                }
            }
        }
    }

    pub(super) fn on_sync(&mut self) {
        let now = self.now_us;
        self.last_sync_us = Some(now);
        if self.sync_lost {
            self.sync_lost = false;
            self.clear_error(emcy::COMMUNICATION);
        }
        if self.nmt != NmtState::Operational {
            return;
        }
        // 1. Apply the RPDOs latched before this SYNC (only the newest one is buffered).
        let mut got_setpoint = false;
        let mut sync_rpdo_configured = false;
        for k in 0..4 {
            let cob = self.od.int(0x1400 + k as u16, 1) as u32;
            if cob & 0x8000_0000 == 0 && self.od.int(0x1400 + k as u16, 2) == 1 {
                sync_rpdo_configured = true;
            }
            if let Some(data) = self.rpdo[k].latched.take() {
                got_setpoint = true;
                self.apply_rpdo(k, &data);
            }
        }
        // 0x2F75: missed synchronous setpoints tolerated in operation enabled.
        if self.state == State402::OperationEnabled && sync_rpdo_configured {
            if got_setpoint {
                self.missed_setpoints = 0;
            } else {
                self.missed_setpoints += 1;
                let tol = self.od.int(0x2F75, 0) as u32;
                if tol > 0 && self.missed_setpoints == tol + 1 {
                    self.comm_error(Some(emcy::RPDO_TIMEOUT));
                }
            }
        } else {
            self.missed_setpoints = 0;
        }
        // 2. The output for [t_k, t_k+1].
        self.update();
        // 3. Sample and send the synchronous TPDOs.
        self.refresh_live();
        for k in 0..4 {
            let cob = self.od.int(0x1800 + k as u16, 1) as u32;
            let ttype = self.od.int(0x1800 + k as u16, 2) as u32;
            if cob & 0x8000_0000 != 0 || !(1..=240).contains(&ttype) {
                continue;
            }
            self.tpdo[k].sync_counter += 1;
            if self.tpdo[k].sync_counter >= ttype {
                self.tpdo[k].sync_counter = 0;
                let data = self.pack_tpdo(k);
                self.tpdo[k].last_sent_us = Some(now);
                self.tpdo[k].last_data = Some(data.clone());
                self.send_tpdo(cob & 0x7FF, &data);
            }
        }
    }

    pub(super) fn mapping(&self, map_index: u16) -> Vec<(u16, u8, u8)> {
        let n = self.od.int(map_index, 0).clamp(0, 8) as u8;
        (1..=n)
            .map(|s| {
                let v = self.od.int(map_index, s) as u32;
                ((v >> 16) as u16, (v >> 8) as u8, v as u8)
            })
            .collect()
    }

    pub(super) fn pack_tpdo(&mut self, k: usize) -> Vec<u8> {
        let mut data = Vec::with_capacity(8);
        for (idx, sub, bits) in self.mapping(0x1A00 + k as u16) {
            let n = usize::from(bits / 8);
            let v = self
                .od
                .get(idx, sub)
                .map(|e| e.value.clone())
                .unwrap_or_default();
            let mut b = v;
            b.resize(n, 0);
            data.extend_from_slice(&b);
        }
        data.truncate(8);
        data
    }

    pub(super) fn on_rpdo(&mut self, k: usize, data: &[u8]) {
        let need: usize = self
            .mapping(0x1600 + k as u16)
            .iter()
            .map(|m| usize::from(m.2 / 8))
            .sum();
        if data.len() < need {
            self.add_error(emcy::PDO_LENGTH, [0; 5]);
            return;
        }
        self.rpdo[k].last_rx_us = Some(self.now_us);
        if self.rpdo[k].deadline_missed {
            self.rpdo[k].deadline_missed = false;
            self.clear_error(emcy::RPDO_TIMEOUT);
        }
        if self.od.int(0x1400 + k as u16, 2) == 1 {
            // Synchronous: executed at the next SYNC; a newer one silently replaces it.
            self.rpdo[k].latched = Some(data.to_vec());
        } else {
            self.apply_rpdo(k, data);
        }
    }

    pub(super) fn apply_rpdo(&mut self, k: usize, data: &[u8]) {
        let mut pos = 0;
        for (idx, sub, bits) in self.mapping(0x1600 + k as u16) {
            let n = usize::from(bits / 8);
            if pos + n > data.len() {
                break;
            }
            let bytes = data[pos..pos + n].to_vec();
            pos += n;
            // A value the drive refuses (e.g. an unsupported mode) is ignored, as over SDO.
            let _ = self.write_object(idx, sub, &bytes);
        }
    }

    pub(super) fn check_event_tpdos(&mut self) {
        if self.nmt != NmtState::Operational {
            return;
        }
        self.refresh_live();
        let now = self.now_us;
        for k in 0..4 {
            let cob = self.od.int(0x1800 + k as u16, 1) as u32;
            let ttype = self.od.int(0x1800 + k as u16, 2);
            if cob & 0x8000_0000 != 0 || !(ttype == 254 || ttype == 255) {
                continue;
            }
            let data = self.pack_tpdo(k);
            let inhibit_us = self.od.int(0x1800 + k as u16, 3) as u64 * 100;
            let timer_us = self.od.int(0x1800 + k as u16, 5) as u64 * 1000;
            let t = &self.tpdo[k];
            let changed = t.last_data.as_deref() != Some(&data[..]);
            let timer_due = timer_us > 0 && t.last_sent_us.is_none_or(|l| now >= l + timer_us);
            let inhibited = inhibit_us > 0 && t.last_sent_us.is_some_and(|l| now < l + inhibit_us);
            if (changed || timer_due) && !inhibited {
                self.tpdo[k].last_sent_us = Some(now);
                self.tpdo[k].last_data = Some(data.clone());
                self.send_tpdo(cob & 0x7FF, &data);
            }
        }
    }

    pub(super) fn refresh_live(&mut self) {
        let pos = self.position_counts(self.q_rad);
        let vel = self.velocity_counts(self.dq_rad_s);
        self.od.set_int(0x6064, 0, i64::from(pos));
        self.od.set_int(0x606C, 0, i64::from(vel));
        let t = self.torque_permille.round() as i64;
        self.od.set_int(0x6077, 0, t);
        self.od.set_int(0x6078, 0, t);
        self.od.set_int(0x6041, 0, i64::from(self.statusword()));
        self.od.set_int(0x1001, 0, i64::from(self.error_register()));
    }

    pub(super) fn error_register(&self) -> u8 {
        let mut r = 0u8;
        for &c in &self.errors {
            r |= 0x01;
            r |= match c >> 12 {
                0x2 => 0x02,
                0x3 => 0x04,
                0x4 => 0x08,
                0x8 => 0x10,
                0xF => 0x80,
                _ => 0,
            };
        }
        r
    }

    pub(super) fn add_error(&mut self, code: u16, mfr: [u8; 5]) {
        if !self.errors.contains(&code) {
            self.errors.push(code);
        }
        // 0x1003: newest first, at most 8; sub0 is the count.
        let n = (self.od.int(0x1003, 0) as u8).min(7);
        for s in (1..=n).rev() {
            let v = self.od.int(0x1003, s);
            self.od.set_int(0x1003, s + 1, v);
        }
        self.od.set_int(0x1003, 1, i64::from(code));
        self.od.set_int(0x1003, 0, i64::from(n + 1));
        self.od.set_int(0x603F, 0, i64::from(code));
        let reg = self.error_register();
        self.od.set_int(0x1001, 0, i64::from(reg));
        let c = code.to_le_bytes();
        self.queue_emcy([c[0], c[1], reg, mfr[0], mfr[1], mfr[2], mfr[3], mfr[4]]);
        self.events.push(DriveEvent::Emcy {
            t_us: self.now_us,
            code,
        });
    }

    pub(super) fn clear_error(&mut self, code: u16) {
        let before = self.errors.len();
        self.errors.retain(|&c| c != code);
        if before != self.errors.len() && self.errors.is_empty() {
            self.od.set_int(0x603F, 0, 0);
            self.queue_emcy([0; 8]);
            self.events.push(DriveEvent::Emcy {
                t_us: self.now_us,
                code: 0,
            });
        }
    }

    pub(super) fn queue_emcy(&mut self, payload: [u8; 8]) {
        if matches!(self.nmt, NmtState::PreOperational | NmtState::Operational) {
            self.emcy_queue.push_back(payload);
        }
    }

    pub(super) fn flush_emcy(&mut self) {
        let cob = self.od.int(0x1014, 0) as u32;
        let inhibit_us = self.od.int(0x1015, 0) as u64 * 100;
        while let Some(p) = self.emcy_queue.front().copied() {
            if cob & 0x8000_0000 != 0 {
                self.emcy_queue.clear();
                return;
            }
            if inhibit_us > 0
                && self
                    .emcy_last_us
                    .is_some_and(|l| self.now_us < l + inhibit_us)
            {
                return;
            }
            self.emcy_queue.pop_front();
            self.emcy_last_us = Some(self.now_us);
            self.send(cob & 0x7FF, &p);
        }
    }

    /// A communication fault (lost heartbeat, SYNC, setpoints; NMT stop; bus-off): EMCY
    /// `code` if given, then the 0x6007 reaction.
    pub(super) fn comm_error(&mut self, code: Option<u16>) {
        if let Some(c) = code {
            self.add_error(c, [0; 5]);
        }
        match self.od.int(0x6007, 0) {
            1 => {
                if matches!(
                    self.state,
                    State402::ReadyToSwitchOn
                        | State402::SwitchedOn
                        | State402::OperationEnabled
                        | State402::QuickStopActive
                ) {
                    self.enter_fault_reaction();
                }
            }
            2 => self.command(Command::DisableVoltage),
            3 => self.command(Command::QuickStop),
            _ => {}
        }
    }
}
