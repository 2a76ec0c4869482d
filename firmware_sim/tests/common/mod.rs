//! A lock-step rig: a scripted master on `mem://` and the plant on the same bus, stepped in one
//! thread so every exchange is deterministic.
#![allow(dead_code)]

use uwml_can::{CanBus, Frame, MemBus};
use uwml_firmware_sim::bus_sim::{DriveBusOptions, DriveBusSim};

pub struct Rig {
    pub master: MemBus,
    plant_bus: MemBus,
    pub sim: DriveBusSim,
    /// Virtual time the rig gives the drives in real-time-style polls [µs].
    pub lockstep: bool,
}

pub fn f(id: u32, data: &[u8]) -> Frame {
    Frame::new(id, data).unwrap()
}

pub fn opts(nodes: &[u8], scenario: &str) -> DriveBusOptions {
    DriveBusOptions {
        nodes: nodes.to_vec(),
        scenario: *uwml_sim::scenario::by_name(scenario).unwrap(),
        seed: 1,
        faults: Vec::new(),
        brake_engage_ms: None,
    }
}

impl Rig {
    pub fn new(name: &str, o: &DriveBusOptions) -> (Rig, Vec<Frame>) {
        let master = MemBus::open(name);
        let mut plant_bus = MemBus::open(name);
        let mut sim = DriveBusSim::new(o).unwrap();
        let mut out = Vec::new();
        sim.power_on(0, &mut out);
        plant_bus.send_batch(&out).unwrap();
        let mut r = Rig {
            master,
            plant_bus,
            sim,
            lockstep: true,
        };
        let boot = r.collect();
        (r, boot)
    }

    fn collect(&mut self) -> Vec<Frame> {
        let mut got = Vec::new();
        while let Ok(Some(mut g)) = self.master.try_recv() {
            g.timestamp_us = 0;
            got.push(g);
        }
        got
    }

    fn pump(&mut self, now_us: u64) {
        let mut out = Vec::new();
        while let Ok(Some(g)) = self.plant_bus.try_recv() {
            self.sim.on_frame(now_us, &g, self.lockstep, &mut out);
        }
        if !out.is_empty() {
            self.plant_bus.send_batch(&out).unwrap();
        }
    }

    /// Send `frames` as one batch, let the plant answer, return what the master receives.
    pub fn exchange(&mut self, frames: &[Frame]) -> Vec<Frame> {
        self.exchange_at(0, frames)
    }

    pub fn exchange_at(&mut self, now_us: u64, frames: &[Frame]) -> Vec<Frame> {
        self.master.send_batch(frames).unwrap();
        self.pump(now_us);
        self.collect()
    }

    /// Advance the drives' own clock (real-time semantics) to `now_us`.
    pub fn poll(&mut self, now_us: u64) -> Vec<Frame> {
        let mut out = Vec::new();
        self.sim.poll(now_us, &mut out);
        if !out.is_empty() {
            self.plant_bus.send_batch(&out).unwrap();
        }
        self.collect()
    }

    pub fn sync(&mut self) -> Vec<Frame> {
        self.exchange(&[f(0x80, &[])])
    }

    /// Expedited SDO download to `node`, asserting the success response.
    pub fn sdo_write(&mut self, node: u8, index: u16, sub: u8, data: &[u8]) {
        let r = self.sdo_write_raw(node, index, sub, data);
        let i = index.to_le_bytes();
        assert_eq!(
            r,
            [0x60, i[0], i[1], sub, 0, 0, 0, 0],
            "SDO write 0x{index:04X}:{sub} on node {node}"
        );
    }

    pub fn sdo_write_raw(&mut self, node: u8, index: u16, sub: u8, data: &[u8]) -> [u8; 8] {
        let cmd = match data.len() {
            1 => 0x2F,
            2 => 0x2B,
            3 => 0x27,
            _ => 0x23,
        };
        let i = index.to_le_bytes();
        let mut p = [cmd, i[0], i[1], sub, 0, 0, 0, 0];
        p[4..4 + data.len()].copy_from_slice(data);
        self.sdo_raw(node, p)
    }

    pub fn sdo_raw(&mut self, node: u8, p: [u8; 8]) -> [u8; 8] {
        let got = self.exchange(&[f(0x600 + u32::from(node), &p)]);
        let resp: Vec<&Frame> = got
            .iter()
            .filter(|g| g.id == 0x580 + u32::from(node))
            .collect();
        assert_eq!(resp.len(), 1, "one SDO response expected, got {got:?}");
        // Cross-check with the independent codec of the master (uwml_canopen).
        let d = uwml_canopen::sdo::SdoResponse::decode(resp[0].payload());
        assert!(
            d.is_ok(),
            "the master's codec rejects {:02X?}: {d:?}",
            resp[0].data
        );
        if let Ok(uwml_canopen::sdo::SdoResponse::Abort { code, .. }) = d {
            assert_eq!(
                code.code(),
                u32::from_le_bytes([
                    resp[0].data[4],
                    resp[0].data[5],
                    resp[0].data[6],
                    resp[0].data[7]
                ])
            );
        }
        resp[0].data
    }

    pub fn sdo_read_u32(&mut self, node: u8, index: u16, sub: u8) -> u32 {
        let i = index.to_le_bytes();
        let r = self.sdo_raw(node, [0x40, i[0], i[1], sub, 0, 0, 0, 0]);
        assert_eq!(r[0] & 0xE0, 0x40, "upload of 0x{index:04X}:{sub}: {r:02X?}");
        u32::from_le_bytes([r[4], r[5], r[6], r[7]])
    }

    /// Configure nodes for CST, start them, enable them via SDO (no SYNC needed).
    pub fn enable_all_via_sdo(&mut self) {
        let nodes: Vec<u8> = self.sim.drives.iter().map(|d| d.node_id()).collect();
        for &n in &nodes {
            self.sdo_write(n, 0x6060, 0, &[10]);
            self.sdo_write(n, 0x6071, 0, &0i16.to_le_bytes());
        }
        self.exchange(&[f(0x000, &[0x01, 0x00])]);
        for &n in &nodes {
            for cw in [0x06u16, 0x07, 0x0F] {
                self.sdo_write(n, 0x6040, 0, &cw.to_le_bytes());
            }
        }
    }
}
