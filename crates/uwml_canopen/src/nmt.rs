//! NMT node control and heartbeat / boot-up frames (CiA 301 §7.2.8).

use crate::cob::{self, NodeId};
use crate::frame_of;
use uwml_can_core::Frame;

/// NMT command specifier (byte 0 of an NMT frame on 0x000).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NmtCommand {
    /// 0x01: start remote node → operational.
    Start,
    /// 0x02: stop remote node → stopped.
    Stop,
    /// 0x80: enter pre-operational.
    EnterPreOperational,
    /// 0x81: reset node (application and communication) → boot-up.
    ResetNode,
    /// 0x82: reset communication → boot-up.
    ResetCommunication,
}

impl NmtCommand {
    /// The command specifier byte.
    pub const fn cs(self) -> u8 {
        match self {
            NmtCommand::Start => 0x01,
            NmtCommand::Stop => 0x02,
            NmtCommand::EnterPreOperational => 0x80,
            NmtCommand::ResetNode => 0x81,
            NmtCommand::ResetCommunication => 0x82,
        }
    }

    /// Parse a command specifier byte.
    pub const fn from_cs(cs: u8) -> Option<NmtCommand> {
        match cs {
            0x01 => Some(NmtCommand::Start),
            0x02 => Some(NmtCommand::Stop),
            0x80 => Some(NmtCommand::EnterPreOperational),
            0x81 => Some(NmtCommand::ResetNode),
            0x82 => Some(NmtCommand::ResetCommunication),
            _ => None,
        }
    }

    /// The NMT frame `[cs, node]`; `None` addresses every node (node byte 0).
    pub fn frame(self, node: Option<NodeId>) -> Frame {
        frame_of(cob::NMT, &[self.cs(), node.map_or(0, NodeId::get)])
    }

    /// The state a node reports after obeying this command (for resets: the boot-up it sends,
    /// after which it is pre-operational).
    pub const fn resulting_state(self) -> NmtState {
        match self {
            NmtCommand::Start => NmtState::Operational,
            NmtCommand::Stop => NmtState::Stopped,
            NmtCommand::EnterPreOperational => NmtState::PreOperational,
            NmtCommand::ResetNode | NmtCommand::ResetCommunication => NmtState::BootUp,
        }
    }
}

/// A decoded NMT command frame: the command and its target (`None` = all nodes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NmtRequest {
    /// The command.
    pub command: NmtCommand,
    /// Addressed node; `None` = broadcast (node byte 0).
    pub node: Option<NodeId>,
}

impl NmtRequest {
    /// Decode an NMT frame (id 0x000, 2 bytes). `None` for anything else; never panics.
    pub fn decode(frame: &Frame) -> Option<NmtRequest> {
        if frame.id != cob::NMT || frame.extended || frame.rtr || frame.len != 2 {
            return None;
        }
        let command = NmtCommand::from_cs(frame.data[0])?;
        let node = match frame.data[1] {
            0 => None,
            n => Some(NodeId::new(n).ok()?),
        };
        Some(NmtRequest { command, node })
    }

    /// Whether this request addresses `node`.
    pub fn addresses(&self, node: NodeId) -> bool {
        self.node.is_none() || self.node == Some(node)
    }
}

/// NMT state as carried in a heartbeat (byte 0, bits 0–6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NmtState {
    /// 0x00: boot-up message (node has just (re)initialised; then pre-operational).
    BootUp,
    /// 0x04: stopped.
    Stopped,
    /// 0x05: operational (PDOs exchanged).
    Operational,
    /// 0x7F: pre-operational (SDO only).
    PreOperational,
}

impl NmtState {
    /// The heartbeat byte.
    pub const fn code(self) -> u8 {
        match self {
            NmtState::BootUp => 0x00,
            NmtState::Stopped => 0x04,
            NmtState::Operational => 0x05,
            NmtState::PreOperational => 0x7F,
        }
    }

    /// Parse a heartbeat byte (the node-guarding toggle bit 7 is ignored).
    pub const fn from_code(code: u8) -> Option<NmtState> {
        match code & 0x7F {
            0x00 => Some(NmtState::BootUp),
            0x04 => Some(NmtState::Stopped),
            0x05 => Some(NmtState::Operational),
            0x7F => Some(NmtState::PreOperational),
            _ => None,
        }
    }

    /// Whether SDO is served in this state (pre-operational and operational; CiA 301).
    pub const fn sdo_allowed(self) -> bool {
        matches!(self, NmtState::PreOperational | NmtState::Operational)
    }

    /// Whether PDOs are exchanged in this state (operational only).
    pub const fn pdo_allowed(self) -> bool {
        matches!(self, NmtState::Operational)
    }
}

/// A heartbeat / boot-up frame (0x700 + node, 1 byte).
pub fn heartbeat_frame(node: NodeId, state: NmtState) -> Frame {
    frame_of(cob::heartbeat(node), &[state.code()])
}

/// A decoded heartbeat: the producer and the state byte it reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Heartbeat {
    /// Producer.
    pub node: NodeId,
    /// Reported state.
    pub state: NmtState,
}

impl Heartbeat {
    /// Decode a heartbeat frame. `None` for anything else (wrong id, length, state byte).
    pub fn decode(frame: &Frame) -> Option<Heartbeat> {
        if frame.extended || frame.rtr || frame.len != 1 {
            return None;
        }
        match cob::classify(frame.id, false) {
            cob::Cob::Heartbeat(node) => Some(Heartbeat {
                node,
                state: NmtState::from_code(frame.data[0])?,
            }),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nmt_bytes() {
        let n5 = NodeId::new(5).unwrap();
        let f = NmtCommand::Start.frame(Some(n5));
        assert_eq!((f.id, f.payload()), (0, &[0x01, 0x05][..]));
        let f = NmtCommand::ResetCommunication.frame(None);
        assert_eq!(f.payload(), &[0x82, 0x00]);
        let r = NmtRequest::decode(&f).unwrap();
        assert_eq!(r.command, NmtCommand::ResetCommunication);
        assert!(r.addresses(n5));
        let hb = heartbeat_frame(n5, NmtState::PreOperational);
        assert_eq!((hb.id, hb.payload()), (0x705, &[0x7F][..]));
        assert_eq!(
            Heartbeat::decode(&hb).unwrap().state,
            NmtState::PreOperational
        );
        assert!(Heartbeat::decode(&frame_of(0x705, &[0x33])).is_none());
    }
}
