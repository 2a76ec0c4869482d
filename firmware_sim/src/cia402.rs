//! The CiA 402 power state machine as a table, annotated with the standard's transition numbers.

/// CiA 402 power states (Fig. "State machine" of CiA 402-2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State402 {
    /// Not ready to switch on (initialising; left automatically, transition 1).
    NotReadyToSwitchOn,
    /// Switch on disabled.
    SwitchOnDisabled,
    /// Ready to switch on.
    ReadyToSwitchOn,
    /// Switched on.
    SwitchedOn,
    /// Operation enabled: the drive follows the target torque.
    OperationEnabled,
    /// Quick stop active.
    QuickStopActive,
    /// Fault reaction active.
    FaultReactionActive,
    /// Fault.
    Fault,
}

impl State402 {
    /// Statusword bits 0–3, 5, 6 of the state (CiA 402 Table "Statusword state coding").
    pub fn statusword_bits(self) -> u16 {
        match self {
            State402::NotReadyToSwitchOn => 0x0000,
            State402::SwitchOnDisabled => 0x0040,
            State402::ReadyToSwitchOn => 0x0021,
            State402::SwitchedOn => 0x0023,
            State402::OperationEnabled => 0x0027,
            State402::QuickStopActive => 0x0007,
            State402::FaultReactionActive => 0x000F,
            State402::Fault => 0x0008,
        }
    }

    /// Whether the power stage may be on (main voltage applied to the motor side).
    pub fn voltage_enabled(self) -> bool {
        matches!(
            self,
            State402::ReadyToSwitchOn
                | State402::SwitchedOn
                | State402::OperationEnabled
                | State402::QuickStopActive
                | State402::FaultReactionActive
        )
    }
}

/// Device-control commands decoded from the controlword 0x6040 (CiA 402 Table
/// "Command coding"); the fault reset (bit 7) is edge-triggered and handled by the caller.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// xxxx_x110 (bits 0–2 = 110).
    Shutdown,
    /// xxxx_0111.
    SwitchOn,
    /// xxxx_1111: switch on + enable operation.
    EnableOperation,
    /// xxxx_xx0x.
    DisableVoltage,
    /// xxxx_x01x.
    QuickStop,
}

/// Decode the command bits of a controlword (bit 7 ignored).
pub fn decode_command(cw: u16) -> Command {
    if cw & 0x02 == 0 {
        Command::DisableVoltage
    } else if cw & 0x04 == 0 {
        Command::QuickStop
    } else if cw & 0x01 == 0 {
        Command::Shutdown
    } else if cw & 0x08 == 0 {
        Command::SwitchOn
    } else {
        Command::EnableOperation
    }
}

/// The transition a command causes from a state, with its CiA 402 number, or `None` when the
/// command does nothing there. Automatic transitions (0, 1, 12 after a completed quick stop,
/// 13, 14) and the fault reset (15) are driven by the drive itself.
pub fn transition(from: State402, cmd: Command) -> Option<(u8, State402)> {
    use Command as C;
    use State402 as S;
    Some(match (from, cmd) {
        (S::SwitchOnDisabled, C::Shutdown) => (2, S::ReadyToSwitchOn),
        (S::ReadyToSwitchOn, C::SwitchOn) => (3, S::SwitchedOn),
        // "Switch on + enable operation" from ready: transitions 3 and 4 in one step.
        (S::ReadyToSwitchOn, C::EnableOperation) => (4, S::OperationEnabled),
        (S::SwitchedOn, C::EnableOperation) => (4, S::OperationEnabled),
        (S::OperationEnabled, C::SwitchOn) => (5, S::SwitchedOn),
        (S::SwitchedOn, C::Shutdown) => (6, S::ReadyToSwitchOn),
        (S::ReadyToSwitchOn, C::DisableVoltage | C::QuickStop) => (7, S::SwitchOnDisabled),
        (S::OperationEnabled, C::Shutdown) => (8, S::ReadyToSwitchOn),
        (S::OperationEnabled, C::DisableVoltage) => (9, S::SwitchOnDisabled),
        (S::SwitchedOn, C::DisableVoltage | C::QuickStop) => (10, S::SwitchOnDisabled),
        (S::OperationEnabled, C::QuickStop) => (11, S::QuickStopActive),
        (S::QuickStopActive, C::DisableVoltage) => (12, S::SwitchOnDisabled),
        (S::QuickStopActive, C::EnableOperation) => (16, S::OperationEnabled),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_of_the_standard_controlwords() {
        assert_eq!(decode_command(0x06), Command::Shutdown);
        assert_eq!(decode_command(0x07), Command::SwitchOn);
        assert_eq!(decode_command(0x0F), Command::EnableOperation);
        assert_eq!(decode_command(0x00), Command::DisableVoltage);
        assert_eq!(decode_command(0x02), Command::QuickStop);
        assert_eq!(decode_command(0x0B), Command::QuickStop);
        assert_eq!(decode_command(0x86), Command::Shutdown);
    }

    #[test]
    fn enable_sequence_and_quick_stop_numbers() {
        use State402 as S;
        assert_eq!(
            transition(S::SwitchOnDisabled, Command::Shutdown),
            Some((2, S::ReadyToSwitchOn))
        );
        assert_eq!(
            transition(S::ReadyToSwitchOn, Command::SwitchOn),
            Some((3, S::SwitchedOn))
        );
        assert_eq!(
            transition(S::SwitchedOn, Command::EnableOperation),
            Some((4, S::OperationEnabled))
        );
        assert_eq!(
            transition(S::OperationEnabled, Command::QuickStop),
            Some((11, S::QuickStopActive))
        );
        assert_eq!(transition(S::Fault, Command::EnableOperation), None);
        assert_eq!(
            transition(S::SwitchOnDisabled, Command::EnableOperation),
            None
        );
        // Masks of python canopen's State402 decode these words to the same states.
        assert_eq!(S::OperationEnabled.statusword_bits() & 0x6F, 0x27);
        assert_eq!(S::QuickStopActive.statusword_bits() & 0x6F, 0x07);
        assert_eq!(S::Fault.statusword_bits() & 0x4F, 0x08);
    }
}
