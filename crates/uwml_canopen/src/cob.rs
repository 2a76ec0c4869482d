//! COB-ID helpers (CiA 301 predefined connection set) and the node id.
//!
//! Shared by the master and the simulated drives: build the identifier of an object for a node,
//! and classify a received identifier back into (object, node).

/// A CANopen node id, 1–127 (0 is "all nodes" in NMT only and never a node's own id).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(u8);

/// A node id outside 1–127.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InvalidNodeId(pub u32);

impl core::fmt::Display for InvalidNodeId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "node id {}: allowed 1–127", self.0)
    }
}

impl core::error::Error for InvalidNodeId {}

impl NodeId {
    /// A node id; 1–127.
    pub const fn new(n: u8) -> Result<NodeId, InvalidNodeId> {
        if n >= 1 && n <= 127 {
            Ok(NodeId(n))
        } else {
            Err(InvalidNodeId(n as u32))
        }
    }

    /// The raw value, 1–127.
    pub const fn get(self) -> u8 {
        self.0
    }
}

impl TryFrom<u8> for NodeId {
    type Error = InvalidNodeId;
    fn try_from(n: u8) -> Result<Self, Self::Error> {
        NodeId::new(n)
    }
}

/// NMT command (node control), always id 0x000.
pub const NMT: u32 = 0x000;
/// SYNC (default COB-ID of 0x1005).
pub const SYNC: u32 = 0x080;
/// EMCY base: 0x080 + node.
pub const EMCY_BASE: u32 = 0x080;
/// TPDO1..4 bases (drive → master): 0x180/0x280/0x380/0x480 + node.
pub const TPDO_BASE: [u32; 4] = [0x180, 0x280, 0x380, 0x480];
/// RPDO1..4 bases (master → drive): 0x200/0x300/0x400/0x500 + node.
pub const RPDO_BASE: [u32; 4] = [0x200, 0x300, 0x400, 0x500];
/// SDO server → client (response) base: 0x580 + node.
pub const SDO_TX_BASE: u32 = 0x580;
/// SDO client → server (request) base: 0x600 + node.
pub const SDO_RX_BASE: u32 = 0x600;
/// Heartbeat / boot-up base: 0x700 + node.
pub const HEARTBEAT_BASE: u32 = 0x700;

/// EMCY COB-ID of a node.
pub const fn emcy(node: NodeId) -> u32 {
    EMCY_BASE + node.0 as u32
}
/// Default TPDO `num` (1–4) COB-ID of a node. `num` outside 1–4 is clamped into range.
pub const fn tpdo(num: u8, node: NodeId) -> u32 {
    TPDO_BASE[pdo_slot(num)] + node.0 as u32
}
/// Default RPDO `num` (1–4) COB-ID of a node. `num` outside 1–4 is clamped into range.
pub const fn rpdo(num: u8, node: NodeId) -> u32 {
    RPDO_BASE[pdo_slot(num)] + node.0 as u32
}
/// SDO response COB-ID (server → client) of a node.
pub const fn sdo_tx(node: NodeId) -> u32 {
    SDO_TX_BASE + node.0 as u32
}
/// SDO request COB-ID (client → server) of a node.
pub const fn sdo_rx(node: NodeId) -> u32 {
    SDO_RX_BASE + node.0 as u32
}
/// Heartbeat / boot-up COB-ID of a node.
pub const fn heartbeat(node: NodeId) -> u32 {
    HEARTBEAT_BASE + node.0 as u32
}

const fn pdo_slot(num: u8) -> usize {
    if num <= 1 {
        0
    } else if num >= 4 {
        3
    } else {
        (num - 1) as usize
    }
}

/// What a standard identifier means in the predefined connection set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cob {
    /// NMT command.
    Nmt,
    /// SYNC.
    Sync,
    /// EMCY of a node.
    Emcy(NodeId),
    /// TPDO `num` (1–4) of a node.
    Tpdo(u8, NodeId),
    /// RPDO `num` (1–4) of a node.
    Rpdo(u8, NodeId),
    /// SDO response (server → client) of a node.
    SdoTx(NodeId),
    /// SDO request (client → server) of a node.
    SdoRx(NodeId),
    /// Heartbeat or boot-up of a node.
    Heartbeat(NodeId),
    /// Anything else (TIME 0x100, LSS, reconfigured COB-IDs, extended ids).
    Other(u32),
}

/// Classify an 11-bit identifier by the predefined connection set.
///
/// PDOs whose COB-ID was reconfigured away from the default are not recognised here; the master
/// matches those against its configured COB-IDs first.
pub fn classify(id: u32, extended: bool) -> Cob {
    if extended || id > 0x7FF {
        return Cob::Other(id);
    }
    let function = id & 0x780;
    let node = (id & 0x7F) as u8;
    let node_id = match NodeId::new(node) {
        Ok(n) => n,
        Err(_) => {
            return match id {
                NMT => Cob::Nmt,
                SYNC => Cob::Sync,
                _ => Cob::Other(id),
            }
        }
    };
    match function {
        0x080 => Cob::Emcy(node_id),
        0x180 => Cob::Tpdo(1, node_id),
        0x280 => Cob::Tpdo(2, node_id),
        0x380 => Cob::Tpdo(3, node_id),
        0x480 => Cob::Tpdo(4, node_id),
        0x200 => Cob::Rpdo(1, node_id),
        0x300 => Cob::Rpdo(2, node_id),
        0x400 => Cob::Rpdo(3, node_id),
        0x500 => Cob::Rpdo(4, node_id),
        0x580 => Cob::SdoTx(node_id),
        0x600 => Cob::SdoRx(node_id),
        0x700 => Cob::Heartbeat(node_id),
        _ => Cob::Other(id),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_every_node() {
        for n in 1..=127u8 {
            let node = NodeId::new(n).unwrap();
            assert_eq!(classify(emcy(node), false), Cob::Emcy(node));
            assert_eq!(classify(sdo_tx(node), false), Cob::SdoTx(node));
            assert_eq!(classify(sdo_rx(node), false), Cob::SdoRx(node));
            assert_eq!(classify(heartbeat(node), false), Cob::Heartbeat(node));
            for k in 1..=4 {
                assert_eq!(classify(tpdo(k, node), false), Cob::Tpdo(k, node));
                assert_eq!(classify(rpdo(k, node), false), Cob::Rpdo(k, node));
            }
        }
        assert_eq!(classify(0, false), Cob::Nmt);
        assert_eq!(classify(0x80, false), Cob::Sync);
        assert_eq!(classify(0x100, false), Cob::Other(0x100));
        assert_eq!(classify(0x181, true), Cob::Other(0x181));
        assert!(NodeId::new(0).is_err() && NodeId::new(128).is_err());
    }
}
