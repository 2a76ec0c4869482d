//! The CiA 402 power state machine as the simulated drive runs it.
//!
//! The states, the controlword commands and the standard's transition table are the master's
//! ([`uwml_canopen::ds402`]): one table for both ends of the bus, so a transition the master
//! expects is the one the drive makes. What is the drive's own lives here: which states have the
//! power stage on (statusword bit 4), and the one Elmo shortcut the standard table does not list.

pub use uwml_canopen::ds402::{Command, State402};

use uwml_canopen::ds402;

/// Whether the power stage may be on (main voltage applied to the motor side): statusword bit 4
/// "voltage enabled" as this drive reports it — from ready to switch on up to the fault reaction.
pub fn voltage_enabled(state: State402) -> bool {
    matches!(
        state,
        State402::ReadyToSwitchOn
            | State402::SwitchedOn
            | State402::OperationEnabled
            | State402::QuickStopActive
            | State402::FaultReactionActive
    )
}

/// The statusword state bits 0–6 of `state`: the state coding of CiA 402 (bits 0–3, 5, 6) with
/// bit 4 set where [`voltage_enabled`] holds.
pub fn statusword_bits(state: State402) -> u16 {
    state.statusword_bits() | if voltage_enabled(state) { 0x0010 } else { 0 }
}

/// The transition a command causes from a state, with its CiA 402 number, or `None` when the
/// command does nothing there: the standard's table ([`ds402::apply`]) plus "switch on + enable
/// operation" (0x0F) accepted in ready to switch on as transitions 3 and 4 in one step, as the
/// Elmo drives do. Automatic transitions (0, 1, 12 after a completed quick stop, 13, 14) and the
/// fault reset (15, edge-triggered on bit 7) are driven by the drive itself.
pub fn transition(from: State402, cmd: Command) -> Option<(u8, State402)> {
    if from == State402::ReadyToSwitchOn && cmd == Command::EnableOperation {
        return Some((4, State402::OperationEnabled));
    }
    ds402::apply(from, cmd).map(|t| (t.number, t.to))
}

#[cfg(test)]
mod tests {
    use super::*;
    use State402 as S;

    const STATES: [State402; 8] = [
        S::NotReadyToSwitchOn,
        S::SwitchOnDisabled,
        S::ReadyToSwitchOn,
        S::SwitchedOn,
        S::OperationEnabled,
        S::QuickStopActive,
        S::FaultReactionActive,
        S::Fault,
    ];

    #[test]
    fn enable_sequence_and_quick_stop_numbers() {
        let c = Command::decode;
        let cmd = |w| c(w).expect("a defined controlword");
        assert_eq!(
            transition(S::SwitchOnDisabled, cmd(0x06)),
            Some((2, S::ReadyToSwitchOn))
        );
        assert_eq!(
            transition(S::ReadyToSwitchOn, cmd(0x07)),
            Some((3, S::SwitchedOn))
        );
        assert_eq!(
            transition(S::SwitchedOn, cmd(0x0F)),
            Some((4, S::OperationEnabled))
        );
        // The Elmo shortcut: 0x0F in ready to switch on is 3 and 4 at once.
        assert_eq!(
            transition(S::ReadyToSwitchOn, cmd(0x0F)),
            Some((4, S::OperationEnabled))
        );
        assert_eq!(
            transition(S::OperationEnabled, cmd(0x0B)),
            Some((11, S::QuickStopActive))
        );
        assert_eq!(transition(S::Fault, Command::EnableOperation), None);
        assert_eq!(
            transition(S::SwitchOnDisabled, Command::EnableOperation),
            None
        );
    }

    #[test]
    fn every_other_transition_is_the_standard_table() {
        let cmds = [
            Command::Shutdown,
            Command::SwitchOn,
            Command::EnableOperation,
            Command::DisableVoltage,
            Command::QuickStop,
        ];
        let mut n = 0;
        for s in STATES {
            for c in cmds {
                if (s, c) == (S::ReadyToSwitchOn, Command::EnableOperation) {
                    continue;
                }
                let want = ds402::apply(s, c).map(|t| (t.number, t.to));
                assert_eq!(transition(s, c), want, "{s:?} + {c:?}");
                n += usize::from(want.is_some());
            }
        }
        // Transitions 2–12 and 16 by command: 2, 3, 4, 5, 6, 7 ×2, 8, 9, 10 ×2, 11, 12, 16.
        assert_eq!(n, 14);
    }

    #[test]
    fn statusword_bits_decode_to_their_state_with_voltage_bit() {
        for s in STATES {
            let sw = statusword_bits(s);
            assert_eq!(State402::from_statusword(sw), Some(s), "{s:?}: {sw:#06x}");
            assert_eq!(sw & 0x0010 != 0, voltage_enabled(s), "{s:?}");
        }
        // The words a master (and python canopen's State402 masks) sees.
        assert_eq!(statusword_bits(S::OperationEnabled), 0x37);
        assert_eq!(statusword_bits(S::ReadyToSwitchOn), 0x31);
        assert_eq!(statusword_bits(S::Fault), 0x08);
    }
}
