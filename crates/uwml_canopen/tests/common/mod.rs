//! A minimal simulated CANopen drive for the master's lock-step tests: expedited SDO server on a
//! map-based object dictionary, NMT with boot-up and heartbeat, PDO mapping from its own
//! objects, synchronous RPDO latched at SYNC, CiA 402 state machine from the shared table.
//! (The full simulated drive is firmware_sim; this one exists so the master's tests need nothing
//! else and can inject faults byte by byte.)
#![allow(dead_code)]

use std::collections::BTreeMap;
use uwml_can::Frame;
use uwml_canopen::cob::{self, NodeId};
use uwml_canopen::drive::{DriveConfig, MasterConfig, Scaling};
use uwml_canopen::ds402::{self, Command, State402};
use uwml_canopen::master::{Actions, Master};
use uwml_canopen::nmt::{heartbeat_frame, NmtCommand, NmtRequest, NmtState};
use uwml_canopen::pdo::{MapEntry, PdoMapping};
use uwml_canopen::sdo::{AbortCode, Initiate, SdoRequest, SdoResponse};

pub fn scaling() -> Scaling {
    Scaling::leg_joint(0.1, 4096.0, 0.9)
}

pub fn config(nodes: &[u8]) -> MasterConfig {
    let drives: Vec<DriveConfig> = nodes
        .iter()
        .map(|&n| DriveConfig::new(NodeId::new(n).unwrap(), scaling()))
        .collect();
    MasterConfig::new(&drives)
}

pub struct SimDrive {
    pub node: NodeId,
    pub od: BTreeMap<(u16, u8), u32>,
    pub nmt: NmtState,
    pub state: State402,
    pub hb_next_us: u64,
    pub latched_cw: Option<u16>,
    pub last_cw: u16,
    pub last_sw_sent: Option<u16>,
    pub position: i32,
    pub velocity: i32,
    pub applied_torque: i16,
    pub silent: bool,
    pub sdo_log: Vec<[u8; 8]>,
}

impl SimDrive {
    pub fn new(n: u8) -> SimDrive {
        let mut od = BTreeMap::new();
        for (k, v) in [
            ((0x1000, 0), 0x0002_0192u32),
            ((0x1017, 0), 0),
            ((0x6502, 0), 1 << 9 | 1 << 7),
            ((0x6060, 0), 0),
            ((0x6061, 0), 0),
        ] {
            od.insert(k, v);
        }
        SimDrive {
            node: NodeId::new(n).unwrap(),
            od,
            nmt: NmtState::BootUp,
            state: State402::SwitchOnDisabled,
            hb_next_us: u64::MAX,
            latched_cw: None,
            last_cw: 0,
            last_sw_sent: None,
            position: 1000,
            velocity: -20,
            applied_torque: 0,
            silent: false,
            sdo_log: Vec::new(),
        }
    }

    fn mapping(&self, index: u16) -> PdoMapping {
        let n = *self.od.get(&(index, 0)).unwrap_or(&0) as usize;
        let e: Vec<MapEntry> = (1..=n)
            .map(|k| MapEntry::from_u32(*self.od.get(&(index, k as u8)).unwrap_or(&0)))
            .collect();
        PdoMapping::new(&e).unwrap_or(PdoMapping::EMPTY)
    }

    fn value(&self, index: u16, sub: u8) -> u64 {
        match (index, sub) {
            (0x6041, 0) => u64::from(self.state.statusword_bits()),
            (0x6064, 0) => self.position as u32 as u64,
            (0x606C, 0) => self.velocity as u32 as u64,
            _ => u64::from(*self.od.get(&(index, sub)).unwrap_or(&0)),
        }
    }

    pub fn handle(&mut self, f: &Frame, now_us: u64) -> Vec<Frame> {
        let mut out = Vec::new();
        if self.silent {
            return out;
        }
        if let Some(r) = NmtRequest::decode(f) {
            if r.addresses(self.node) {
                match r.command {
                    NmtCommand::ResetNode | NmtCommand::ResetCommunication => {
                        out.push(heartbeat_frame(self.node, NmtState::BootUp));
                        self.nmt = NmtState::PreOperational;
                        self.hb_next_us =
                            now_us + 1000 * u64::from(self.value(0x1017, 0) as u16).max(1);
                    }
                    c => {
                        self.nmt = c.resulting_state();
                        if self.nmt == NmtState::Operational {
                            // Event TPDOs go out once on entering operational.
                            self.last_sw_sent = None;
                            out.extend(self.event_tpdos());
                        }
                    }
                }
            }
            return out;
        }
        if f.id == cob::sdo_rx(self.node) && self.nmt.sdo_allowed() {
            self.sdo_log.push(f.data);
            let r = match SdoRequest::decode(f.payload()) {
                Ok(r) => r,
                Err(_) => return out,
            };
            let resp = match r {
                SdoRequest::InitiateUpload { index, sub } => {
                    if index == 0x1234 {
                        SdoResponse::Abort {
                            index,
                            sub,
                            code: AbortCode::NoObject,
                        }
                    } else {
                        let v = (self.value(index, sub) as u32).to_le_bytes();
                        SdoResponse::InitiateUpload {
                            index,
                            sub,
                            init: Initiate::expedited(&v).unwrap(),
                        }
                    }
                }
                SdoRequest::InitiateDownload {
                    index,
                    sub,
                    init: Initiate::Expedited { data, len, .. },
                } => {
                    let mut b = [0u8; 4];
                    b[..len as usize].copy_from_slice(&data[..len as usize]);
                    let v = u32::from_le_bytes(b);
                    if index == 0x6061 {
                        SdoResponse::Abort {
                            index,
                            sub,
                            code: AbortCode::ReadOnly,
                        }
                    } else {
                        self.od.insert((index, sub), v);
                        if (index, sub) == (0x6060, 0) {
                            self.od.insert((0x6061, 0), v);
                        }
                        if (index, sub) == (0x1017, 0) {
                            self.hb_next_us = now_us + 1000 * u64::from(v.max(1));
                        }
                        SdoResponse::InitiateDownload { index, sub }
                    }
                }
                SdoRequest::InitiateDownload { index, sub, .. } => SdoResponse::Abort {
                    index,
                    sub,
                    code: AbortCode::UnsupportedAccess,
                },
                _ => return out,
            };
            out.push(Frame::new(cob::sdo_tx(self.node), &resp.encode()).unwrap());
            return out;
        }
        if f.id == 0x080 && self.nmt == NmtState::Operational {
            out.extend(self.on_sync());
            return out;
        }
        if f.id == cob::rpdo(1, self.node) && self.nmt == NmtState::Operational {
            let m = self.mapping(0x1600);
            let mut v = [0u64; 8];
            if m.unpack(f.payload(), &mut v).is_ok() {
                for (e, x) in m.entries().iter().zip(v) {
                    if e.index == 0x6040 {
                        self.latched_cw = Some(x as u16);
                    }
                    if e.index == 0x6071 {
                        self.od.insert((0x6071, 0), x as u32);
                    }
                }
            }
        }
        out
    }

    /// SYNC: apply the latched controlword (CiA 402 table), sample TPDO1, event TPDO2.
    fn on_sync(&mut self) -> Vec<Frame> {
        if let Some(cw) = self.latched_cw.take() {
            let rising = cw & 0x80 != 0 && self.last_cw & 0x80 == 0;
            self.last_cw = cw;
            if let Some(c) = Command::decode(cw) {
                if c != Command::FaultReset || rising {
                    if let Some(t) = ds402::apply(self.state, c) {
                        self.state = t.to;
                    }
                }
            }
            self.applied_torque = if self.state == State402::OperationEnabled {
                self.od.get(&(0x6071, 0)).copied().unwrap_or(0) as u16 as i16
            } else {
                0
            };
        }
        let mut out = Vec::new();
        let cob1 = *self
            .od
            .get(&(0x1800, 1))
            .unwrap_or(&cob::tpdo(1, self.node));
        if cob1 & 0x8000_0000 == 0 {
            let m = self.mapping(0x1A00);
            let vals: Vec<u64> = m
                .entries()
                .iter()
                .map(|e| self.value(e.index, e.sub))
                .collect();
            let (d, n) = m.pack(&vals).unwrap();
            out.push(Frame::new(cob1 & 0x7FF, &d[..n as usize]).unwrap());
        }
        out.extend(self.event_tpdos());
        out
    }

    fn event_tpdos(&mut self) -> Vec<Frame> {
        let mut out = Vec::new();
        let cob2 = *self.od.get(&(0x1801, 1)).unwrap_or(&0x8000_0000);
        let sw = self.state.statusword_bits();
        if cob2 & 0x8000_0000 == 0
            && self.nmt == NmtState::Operational
            && self.last_sw_sent != Some(sw)
        {
            let m = self.mapping(0x1A01);
            let vals: Vec<u64> = m
                .entries()
                .iter()
                .map(|e| self.value(e.index, e.sub))
                .collect();
            let (d, n) = m.pack(&vals).unwrap();
            out.push(Frame::new(cob2 & 0x7FF, &d[..n as usize]).unwrap());
            self.last_sw_sent = Some(sw);
        }
        out
    }

    /// Heartbeat producer.
    pub fn tick(&mut self, now_us: u64) -> Vec<Frame> {
        let mut out = Vec::new();
        if self.silent {
            return out;
        }
        if now_us >= self.hb_next_us && self.nmt != NmtState::BootUp {
            out.push(heartbeat_frame(self.node, self.nmt));
            let p = u64::from(self.value(0x1017, 0) as u16);
            self.hb_next_us = if p == 0 { u64::MAX } else { now_us + 1000 * p };
        }
        out
    }

    /// A drive fault: 13 → 14 (fault reaction finished at once).
    pub fn fault(&mut self) -> Vec<Frame> {
        self.state = State402::Fault;
        let mut out =
            vec![Frame::new(cob::emcy(self.node), &[0x10, 0x23, 0x03, 0x00, 0, 0, 0, 0]).unwrap()];
        out.extend(self.event_tpdos());
        out
    }
}

/// A lock-step bench: a master and simulated drives, one call = 1 ms.
pub struct Bench {
    pub master: Master,
    pub drives: Vec<SimDrive>,
    pub now_us: u64,
    pub out: Actions,
    pub log: Vec<Frame>,
    pub events: Vec<uwml_canopen::master::Event>,
    pub rx: Vec<Frame>,
    pub cyclic: bool,
    pub torque: Vec<f64>,
}

impl Bench {
    pub fn new(nodes: &[u8]) -> Bench {
        Bench {
            master: Master::new(config(nodes)),
            drives: nodes.iter().map(|&n| SimDrive::new(n)).collect(),
            now_us: 0,
            out: Actions::new(),
            log: Vec::new(),
            events: Vec::new(),
            rx: Vec::new(),
            cyclic: false,
            torque: vec![0.0; nodes.len()],
        }
    }

    /// Deliver the master's pending frames to the drives (and log them).
    pub fn flush(&mut self) {
        let frames: Vec<Frame> = self.out.frames.as_slice().to_vec();
        self.events.extend_from_slice(self.out.events.as_slice());
        self.out.clear();
        for f in frames {
            self.log.push(f);
            for d in &mut self.drives {
                let r = d.handle(&f, self.now_us);
                self.rx.extend(r);
            }
        }
    }

    /// One millisecond: (SYNC), drives answer, master polls, (RPDOs).
    pub fn step(&mut self) {
        if self.cyclic {
            self.master.on_sync(self.now_us, &mut self.out);
        }
        for _ in 0..8 {
            self.flush();
            let t = self.now_us;
            for d in &mut self.drives {
                self.rx.extend(d.tick(t));
            }
            let rx = std::mem::take(&mut self.rx);
            self.master.poll(self.now_us, &rx, &mut self.out);
            if self.out.frames.is_empty() {
                break;
            }
        }
        if self.cyclic {
            let torque = self.torque.clone();
            self.master.finish_cycle(&torque, &mut self.out);
        }
        self.flush();
        self.now_us += 1000;
    }

    pub fn run_until(&mut self, max_ms: u64, mut done: impl FnMut(&Bench) -> bool) -> bool {
        for _ in 0..max_ms {
            if done(self) {
                return true;
            }
            self.step();
        }
        done(self)
    }
}
