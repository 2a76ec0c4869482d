//! Writes to the object dictionary with their checks and side effects (PDO communication
//! and mapping rules, 402 mode and limits), and the SDO server's view of the dictionary.

use super::*;

impl Drive {
    /// Validation and side effects of a write to (index, sub) with `data` (already checked for
    /// existence, access and length when it comes from SDO).
    pub(super) fn write_object(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        let entry = self.od.get(index, sub).ok_or(AbortCode::NoObject.code())?;
        let dt = entry.data_type;
        let v = decode_int(dt, data);
        if dt.size().is_some() {
            if let Some(lo) = entry.low {
                if v < lo {
                    return Err(AbortCode::ValueTooLow.code());
                }
            }
            if let Some(hi) = entry.high {
                if v > hi {
                    return Err(AbortCode::ValueTooHigh.code());
                }
            }
        }
        match index {
            0x1003 => {
                if v != 0 {
                    return Err(AbortCode::ValueRange.code());
                }
                for s in 1..=8 {
                    self.od.set_int(0x1003, s, 0);
                }
            }
            0x1005 => {
                // This drive consumes SYNC only (bit 30 = producer) with an 11-bit id.
                if v as u32 & 0x6000_0000 != 0 {
                    return Err(AbortCode::ValueRange.code());
                }
            }
            0x1014 => {
                if v as u32 & 0x2000_0000 != 0 {
                    return Err(AbortCode::ValueRange.code());
                }
            }
            0x1016 => {
                let node = ((v as u32 >> 16) & 0xFF) as u8;
                let time = v as u32 & 0xFFFF;
                if time > 0 {
                    for s in 1..=4u8 {
                        let o = self.od.int(0x1016, s) as u32;
                        if s != sub && (o & 0xFFFF) > 0 && ((o >> 16) & 0xFF) as u8 == node {
                            return Err(AbortCode::ParameterIncompatibility.code());
                        }
                    }
                }
            }
            0x1017 => {
                self.next_hb_us = self.now_us + v as u64 * 1000;
            }
            0x1400..=0x1403 | 0x1800..=0x1803 => self.check_pdo_comm(index, sub, v)?,
            0x1600..=0x1603 | 0x1A00..=0x1A03 => self.check_pdo_map(index, sub, v)?,
            0x6060 => {
                let supported = self.od.int(0x6502, 0) as u32;
                let ok = v == 0 || ((1..=32).contains(&v) && supported & (1 << (v - 1)) != 0);
                if !ok {
                    return Err(AbortCode::ValueRange.code());
                }
                if self.state == State402::OperationEnabled && v != self.od.int(0x6061, 0) {
                    return Err(AbortCode::CannotStoreDeviceState.code());
                }
            }
            0x6075 | 0x6076 => {
                if v <= 0 {
                    return Err(AbortCode::ValueTooLow.code());
                }
            }
            0x2F01 => {
                if data.len() > 32 {
                    return Err(AbortCode::LengthTooHigh.code());
                }
            }
            _ => {}
        }
        self.od.set_bytes(index, sub, data);
        match index {
            0x1016 => self.rebuild_consumers(),
            0x6040 => self.apply_controlword(v as u16),
            0x6060 => self.od.set_int(0x6061, 0, v),
            _ => {}
        }
        Ok(())
    }

    pub(super) fn check_pdo_comm(&self, index: u16, sub: u8, v: i64) -> Result<(), u32> {
        let is_tpdo = index >= 0x1800;
        let valid = self.od.int(index, 1) as u32 & 0x8000_0000 == 0;
        match sub {
            1 => {
                let new = v as u32;
                if new & 0x2000_0000 != 0 {
                    return Err(AbortCode::ValueRange.code()); // 29-bit PDOs not supported
                }
                let old = self.od.int(index, 1) as u32;
                // The CAN-ID of a valid PDO may not change: invalidate it first (CiA 301).
                if valid && new & 0x8000_0000 == 0 && (new & 0x7FF) != (old & 0x7FF) {
                    return Err(AbortCode::ValueRange.code());
                }
                if new & 0x7FF == 0 {
                    return Err(AbortCode::ValueRange.code());
                }
            }
            2 => {
                let ok = if is_tpdo {
                    (1..=240).contains(&v) || v == 254 || v == 255
                } else {
                    matches!(v, 1 | 254 | 255)
                };
                if !ok {
                    return Err(AbortCode::ValueRange.code());
                }
            }
            3 => {
                if is_tpdo && valid {
                    return Err(AbortCode::ValueRange.code());
                }
            }
            _ => {}
        }
        Ok(())
    }

    pub(super) fn check_pdo_map(&self, index: u16, sub: u8, v: i64) -> Result<(), u32> {
        let is_tpdo = index >= 0x1A00;
        let comm = if is_tpdo {
            index - 0x1A00 + 0x1800
        } else {
            index - 0x1600 + 0x1400
        };
        if self.od.int(comm, 1) as u32 & 0x8000_0000 == 0 {
            return Err(AbortCode::UnsupportedAccess.code()); // remap only while the PDO is invalid
        }
        if sub == 0 {
            if v > 8 {
                return Err(AbortCode::ValueTooHigh.code());
            }
            let mut bits = 0u32;
            for s in 1..=v as u8 {
                let m = self.od.int(index, s) as u32;
                self.check_map_entry(is_tpdo, m)
                    .map_err(|_| AbortCode::ParameterIncompatibility.code())?;
                bits += m & 0xFF;
            }
            if bits > 64 {
                return Err(AbortCode::MappingTooLong.code());
            }
        } else {
            if self.od.int(index, 0) != 0 {
                return Err(AbortCode::UnsupportedAccess.code()); // entries change only with sub0 = 0
            }
            if v != 0 {
                self.check_map_entry(is_tpdo, v as u32)?;
            }
        }
        Ok(())
    }

    pub(super) fn check_map_entry(&self, is_tpdo: bool, m: u32) -> Result<(), u32> {
        let (idx, sub, bits) = ((m >> 16) as u16, (m >> 8) as u8, m & 0xFF);
        let e = self.od.get(idx, sub).ok_or(AbortCode::NoObject.code())?;
        let access_ok = if is_tpdo {
            e.access.readable()
        } else {
            e.access.writable()
        };
        if !e.pdo_mappable || !access_ok {
            return Err(AbortCode::NotMappable.code());
        }
        if e.data_type.size().map(|s| s as u32 * 8) != Some(bits) {
            return Err(AbortCode::ParameterIncompatibility.code());
        }
        Ok(())
    }
}

impl OdAccess for Drive {
    fn sdo_read(&mut self, index: u16, sub: u8) -> Result<Vec<u8>, u32> {
        if !self.od.has_index(index) {
            return Err(AbortCode::NoObject.code());
        }
        self.refresh_live();
        let e = self
            .od
            .get(index, sub)
            .ok_or(AbortCode::NoSubIndex.code())?;
        if !e.access.readable() {
            return Err(AbortCode::WriteOnly.code());
        }
        Ok(e.value.clone())
    }

    fn sdo_check_write(&mut self, index: u16, sub: u8) -> Result<(), u32> {
        if !self.od.has_index(index) {
            return Err(AbortCode::NoObject.code());
        }
        let e = self
            .od
            .get(index, sub)
            .ok_or(AbortCode::NoSubIndex.code())?;
        match e.access {
            Access::Rw | Access::Wo => Ok(()),
            Access::Ro | Access::Const => Err(AbortCode::ReadOnly.code()),
        }
    }

    fn sdo_size(&self, index: u16, sub: u8) -> Option<usize> {
        self.od.get(index, sub).and_then(|e| e.data_type.size())
    }

    fn sdo_write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        self.sdo_check_write(index, sub)?;
        let e = self
            .od
            .get(index, sub)
            .ok_or(AbortCode::NoSubIndex.code())?;
        if let Some(n) = e.data_type.size() {
            if data.len() > n {
                return Err(AbortCode::LengthTooHigh.code());
            }
            if data.len() < n {
                return Err(AbortCode::LengthTooLow.code());
            }
        }
        self.write_object(index, sub, data)
    }
}
