//! CiA 402 drive profile building blocks: statusword decode, controlword commands, the power
//! state machine as a table annotated with the standard's transition numbers, and modes of
//! operation. Transport-independent (CANopen or CoE) and shared with the simulated drives.

/// Controlword 0x6040, statusword 0x6041, modes 0x6060/0x6061, supported modes 0x6502.
pub mod objects {
    /// Controlword (u16).
    pub const CONTROLWORD: u16 = 0x6040;
    /// Statusword (u16).
    pub const STATUSWORD: u16 = 0x6041;
    /// Quick stop option code (i16).
    pub const QUICK_STOP_OPTION: u16 = 0x605A;
    /// Fault reaction option code (i16).
    pub const FAULT_REACTION_OPTION: u16 = 0x605E;
    /// Abort connection option code (i16): reaction to a lost heartbeat / bus-off.
    pub const ABORT_CONNECTION_OPTION: u16 = 0x6007;
    /// Modes of operation (i8).
    pub const MODES_OF_OPERATION: u16 = 0x6060;
    /// Modes of operation display (i8).
    pub const MODES_OF_OPERATION_DISPLAY: u16 = 0x6061;
    /// Position actual value (i32) [counts].
    pub const POSITION_ACTUAL: u16 = 0x6064;
    /// Velocity actual value (i32) [counts/s].
    pub const VELOCITY_ACTUAL: u16 = 0x606C;
    /// Target torque (i16) [‰ of rated].
    pub const TARGET_TORQUE: u16 = 0x6071;
    /// Max torque (u16) [‰ of rated].
    pub const MAX_TORQUE: u16 = 0x6072;
    /// Rated current (u32) [mA].
    pub const RATED_CURRENT: u16 = 0x6075;
    /// Rated torque (u32) [mN·m].
    pub const RATED_TORQUE: u16 = 0x6076;
    /// Torque actual value (i16) [‰ of rated].
    pub const TORQUE_ACTUAL: u16 = 0x6077;
    /// Interpolation time period (record: sub 1 u8 value, sub 2 i8 index; 1 ms = {1, −3}).
    pub const INTERPOLATION_PERIOD: u16 = 0x60C2;
    /// Supported drive modes (u32); bit 9 = CST.
    pub const SUPPORTED_DRIVE_MODES: u16 = 0x6502;
}

/// Power state of the CiA 402 state machine, decoded from the statusword.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum State402 {
    /// Not ready to switch on (xxxx xxxx x0xx 0000 under mask 0x4F).
    NotReadyToSwitchOn,
    /// Switch on disabled (x1xx 0000 under mask 0x4F).
    SwitchOnDisabled,
    /// Ready to switch on (x01x 0001 under mask 0x6F).
    ReadyToSwitchOn,
    /// Switched on (x01x 0011 under mask 0x6F).
    SwitchedOn,
    /// Operation enabled (x01x 0111 under mask 0x6F): the drive follows its setpoint.
    OperationEnabled,
    /// Quick stop active (x00x 0111 under mask 0x6F).
    QuickStopActive,
    /// Fault reaction active (x0xx 1111 under mask 0x4F).
    FaultReactionActive,
    /// Fault (x0xx 1000 under mask 0x4F).
    Fault,
}

impl State402 {
    /// Decode the statusword's state bits (0, 1, 2, 3, 5, 6). `None` for a pattern CiA 402 does
    /// not define.
    pub const fn from_statusword(sw: u16) -> Option<State402> {
        match sw & 0x4F {
            0x00 => return Some(State402::NotReadyToSwitchOn),
            0x40 => return Some(State402::SwitchOnDisabled),
            0x0F => return Some(State402::FaultReactionActive),
            0x08 => return Some(State402::Fault),
            _ => {}
        }
        match sw & 0x6F {
            0x21 => Some(State402::ReadyToSwitchOn),
            0x23 => Some(State402::SwitchedOn),
            0x27 => Some(State402::OperationEnabled),
            0x07 => Some(State402::QuickStopActive),
            _ => None,
        }
    }

    /// A statusword showing this state (the state bits only, plus bit 4 "voltage enabled" where
    /// the power stage is on) — for simulated drives.
    pub const fn statusword_bits(self) -> u16 {
        match self {
            State402::NotReadyToSwitchOn => 0x0000,
            State402::SwitchOnDisabled => 0x0040,
            State402::ReadyToSwitchOn => 0x0021,
            State402::SwitchedOn => 0x0023,
            State402::OperationEnabled => 0x0037,
            State402::QuickStopActive => 0x0017,
            State402::FaultReactionActive => 0x001F,
            State402::Fault => 0x0008,
        }
    }

    /// Whether the power stage may drive the motor (operation enabled or quick stop active);
    /// the holding brake is released only here.
    pub const fn torque_on(self) -> bool {
        matches!(self, State402::OperationEnabled | State402::QuickStopActive)
    }
}

/// Statusword 0x6041 with named bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Statusword(pub u16);

impl Statusword {
    /// The power state, if the bits form one.
    pub const fn state(self) -> Option<State402> {
        State402::from_statusword(self.0)
    }
    /// Bit 3: fault.
    pub const fn fault(self) -> bool {
        self.0 & 0x0008 != 0
    }
    /// Bit 4: voltage enabled.
    pub const fn voltage_enabled(self) -> bool {
        self.0 & 0x0010 != 0
    }
    /// Bit 7: warning.
    pub const fn warning(self) -> bool {
        self.0 & 0x0080 != 0
    }
    /// Bit 9: remote (controlword is processed).
    pub const fn remote(self) -> bool {
        self.0 & 0x0200 != 0
    }
    /// Bit 10: target reached.
    pub const fn target_reached(self) -> bool {
        self.0 & 0x0400 != 0
    }
    /// Bit 11: internal limit active.
    pub const fn internal_limit(self) -> bool {
        self.0 & 0x0800 != 0
    }
    /// Bit 12, in CST: the drive follows the target torque.
    pub const fn following_target(self) -> bool {
        self.0 & 0x1000 != 0
    }
}

/// Controlword commands (CiA 402 table 31), as the full word this master sends (bits 0–3 and 7;
/// the other bits 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Command {
    /// 0x06: transitions 2, 6, 8.
    Shutdown,
    /// 0x07: transition 3 (switch on) and 5 (disable operation).
    SwitchOn,
    /// 0x0F: transitions 4, 16.
    EnableOperation,
    /// 0x00: transitions 7, 9, 10, 12.
    DisableVoltage,
    /// 0x02: transitions 7, 10, 11.
    QuickStop,
    /// 0x80: transition 15 — only on the rising edge of bit 7; send a word with bit 7 clear first.
    FaultReset,
}

impl Command {
    /// The controlword.
    pub const fn word(self) -> u16 {
        match self {
            Command::Shutdown => 0x0006,
            Command::SwitchOn => 0x0007,
            Command::EnableOperation => 0x000F,
            Command::DisableVoltage => 0x0000,
            Command::QuickStop => 0x0002,
            Command::FaultReset => 0x0080,
        }
    }

    /// Decode a received controlword as a drive does (CiA 402 table 31 bit patterns; bit 7 is
    /// reported as `FaultReset` regardless of edge — the drive checks the edge).
    pub const fn decode(cw: u16) -> Option<Command> {
        if cw & 0x0080 != 0 {
            return Some(Command::FaultReset);
        }
        if cw & 0x0002 == 0 {
            return Some(Command::DisableVoltage); // xxxx xx0x
        }
        if cw & 0x0006 == 0x0002 {
            return Some(Command::QuickStop); // xxxx x01x
        }
        match cw & 0x000F {
            0x06 | 0x0E => Some(Command::Shutdown), // xxxx x110
            0x07 => Some(Command::SwitchOn),        // xxxx 0111 (also disable operation)
            0x0F => Some(Command::EnableOperation), // xxxx 1111
            _ => None,
        }
    }
}

/// Source of a power-state transition: the state (`None` = any state, for 13) and the trigger.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Trigger {
    /// A controlword command.
    Command(Command),
    /// The drive itself (initialisation done, fault detected, fault reaction finished).
    Automatic,
}

/// One row of the CiA 402 transition table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Transition {
    /// The standard's transition number.
    pub number: u8,
    /// From this state; `None` = any state (transition 13).
    pub from: Option<State402>,
    /// To this state.
    pub to: State402,
    /// What causes it.
    pub trigger: Trigger,
}

const fn t(number: u8, from: State402, to: State402, c: Command) -> Transition {
    Transition {
        number,
        from: Some(from),
        to,
        trigger: Trigger::Command(c),
    }
}

use State402::*;

/// The CiA 402 power state machine (figure "state machine of the drive", transitions 0–16).
/// Rows with two triggers (7, 10, 12) appear twice.
pub const TRANSITIONS: [Transition; 20] = [
    Transition {
        number: 0,
        from: None,
        to: NotReadyToSwitchOn,
        trigger: Trigger::Automatic,
    },
    Transition {
        number: 1,
        from: Some(NotReadyToSwitchOn),
        to: SwitchOnDisabled,
        trigger: Trigger::Automatic,
    },
    t(2, SwitchOnDisabled, ReadyToSwitchOn, Command::Shutdown),
    t(3, ReadyToSwitchOn, SwitchedOn, Command::SwitchOn),
    t(4, SwitchedOn, OperationEnabled, Command::EnableOperation),
    t(5, OperationEnabled, SwitchedOn, Command::SwitchOn),
    t(6, SwitchedOn, ReadyToSwitchOn, Command::Shutdown),
    t(
        7,
        ReadyToSwitchOn,
        SwitchOnDisabled,
        Command::DisableVoltage,
    ),
    t(7, ReadyToSwitchOn, SwitchOnDisabled, Command::QuickStop),
    t(8, OperationEnabled, ReadyToSwitchOn, Command::Shutdown),
    t(
        9,
        OperationEnabled,
        SwitchOnDisabled,
        Command::DisableVoltage,
    ),
    t(10, SwitchedOn, SwitchOnDisabled, Command::DisableVoltage),
    t(10, SwitchedOn, SwitchOnDisabled, Command::QuickStop),
    t(11, OperationEnabled, QuickStopActive, Command::QuickStop),
    t(
        12,
        QuickStopActive,
        SwitchOnDisabled,
        Command::DisableVoltage,
    ),
    Transition {
        number: 13,
        from: None,
        to: FaultReactionActive,
        trigger: Trigger::Automatic,
    },
    Transition {
        number: 14,
        from: Some(FaultReactionActive),
        to: Fault,
        trigger: Trigger::Automatic,
    },
    t(15, Fault, SwitchOnDisabled, Command::FaultReset),
    t(
        16,
        QuickStopActive,
        OperationEnabled,
        Command::EnableOperation,
    ),
    // 12 also happens on the drive's own once a quick stop completes with option codes 1–4.
    Transition {
        number: 12,
        from: Some(QuickStopActive),
        to: SwitchOnDisabled,
        trigger: Trigger::Automatic,
    },
];

/// The transition a command causes from `from`, if any (a drive's view; used by the simulated
/// drives). Commands that are not a transition from `from` leave the state unchanged.
pub fn apply(from: State402, command: Command) -> Option<&'static Transition> {
    TRANSITIONS
        .iter()
        .find(|tr| tr.from == Some(from) && tr.trigger == Trigger::Command(command))
}

/// How far up the power ladder the master wants a drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Target402 {
    /// Switch on disabled (power stage off, brake engaged).
    SwitchOnDisabled,
    /// Ready to switch on.
    ReadyToSwitchOn,
    /// Switched on (power stage on, no torque).
    SwitchedOn,
    /// Operation enabled (following the target torque).
    OperationEnabled,
}

impl Target402 {
    /// The state.
    pub const fn state(self) -> State402 {
        match self {
            Target402::SwitchOnDisabled => SwitchOnDisabled,
            Target402::ReadyToSwitchOn => ReadyToSwitchOn,
            Target402::SwitchedOn => SwitchedOn,
            Target402::OperationEnabled => OperationEnabled,
        }
    }
}

/// The next step from `from` toward `target`: the transition number and the command, or `None`
/// when `from` is the target or the path needs an action the master must not take on its own:
/// leaving Fault (15 needs an explicit, edge-triggered reset) or the automatic states (0, 1, 13,
/// 14). From quick stop active, a request is explicit by definition: 16 back to operation
/// enabled, or 12 to switch on disabled for any lower target.
pub fn next_step(from: State402, target: Target402) -> Option<(u8, Command)> {
    use Target402 as T;
    let step = match (from, target) {
        (SwitchOnDisabled, T::SwitchOnDisabled) => return None,
        (SwitchOnDisabled, _) => (2, Command::Shutdown),
        (ReadyToSwitchOn, T::SwitchOnDisabled) => (7, Command::DisableVoltage),
        (ReadyToSwitchOn, T::ReadyToSwitchOn) => return None,
        (ReadyToSwitchOn, _) => (3, Command::SwitchOn),
        (SwitchedOn, T::SwitchOnDisabled) => (10, Command::DisableVoltage),
        (SwitchedOn, T::ReadyToSwitchOn) => (6, Command::Shutdown),
        (SwitchedOn, T::SwitchedOn) => return None,
        (SwitchedOn, T::OperationEnabled) => (4, Command::EnableOperation),
        (OperationEnabled, T::SwitchOnDisabled) => (9, Command::DisableVoltage),
        (OperationEnabled, T::ReadyToSwitchOn) => (8, Command::Shutdown),
        (OperationEnabled, T::SwitchedOn) => (5, Command::SwitchOn),
        (OperationEnabled, T::OperationEnabled) => return None,
        (QuickStopActive, T::OperationEnabled) => (16, Command::EnableOperation),
        (QuickStopActive, _) => (12, Command::DisableVoltage),
        (Fault | FaultReactionActive | NotReadyToSwitchOn, _) => return None,
    };
    Some(step)
}

/// The controlword that holds a drive in `state` without causing any transition (sent while
/// the master has no request, so the master never changes the power state unasked).
pub const fn hold_command(state: State402) -> Command {
    match state {
        NotReadyToSwitchOn | SwitchOnDisabled | Fault | FaultReactionActive => {
            Command::DisableVoltage
        }
        ReadyToSwitchOn => Command::Shutdown,
        SwitchedOn => Command::SwitchOn,
        OperationEnabled => Command::EnableOperation,
        QuickStopActive => Command::QuickStop,
    }
}

/// Modes of operation 0x6060 / 0x6061 (i8).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OpMode {
    /// 1: profile position.
    ProfilePosition,
    /// 3: profile velocity.
    ProfileVelocity,
    /// 4: profile torque.
    ProfileTorque,
    /// 6: homing.
    Homing,
    /// 7: interpolated position.
    InterpolatedPosition,
    /// 8: cyclic synchronous position.
    Csp,
    /// 9: cyclic synchronous velocity.
    Csv,
    /// 10: cyclic synchronous torque (this project's mode).
    Cst,
    /// Any other value (0 = no mode, negatives = manufacturer-specific).
    Other(i8),
}

impl OpMode {
    /// The object value.
    pub const fn code(self) -> i8 {
        match self {
            OpMode::ProfilePosition => 1,
            OpMode::ProfileVelocity => 3,
            OpMode::ProfileTorque => 4,
            OpMode::Homing => 6,
            OpMode::InterpolatedPosition => 7,
            OpMode::Csp => 8,
            OpMode::Csv => 9,
            OpMode::Cst => 10,
            OpMode::Other(c) => c,
        }
    }
    /// From the object value.
    pub const fn from_code(c: i8) -> OpMode {
        match c {
            1 => OpMode::ProfilePosition,
            3 => OpMode::ProfileVelocity,
            4 => OpMode::ProfileTorque,
            6 => OpMode::Homing,
            7 => OpMode::InterpolatedPosition,
            8 => OpMode::Csp,
            9 => OpMode::Csv,
            10 => OpMode::Cst,
            c => OpMode::Other(c),
        }
    }
    /// Bit of 0x6502 that says the mode is supported (CiA 402: bit = code − 1 for 1–10).
    pub const fn supported_bit(self) -> Option<u32> {
        let c = self.code();
        if c >= 1 && c <= 10 {
            Some(1 << (c - 1))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statusword_patterns_of_canopen_md() {
        assert_eq!(State402::from_statusword(0x0000), Some(NotReadyToSwitchOn));
        assert_eq!(State402::from_statusword(0x0040), Some(SwitchOnDisabled));
        assert_eq!(State402::from_statusword(0x0250), Some(SwitchOnDisabled));
        assert_eq!(State402::from_statusword(0x0021), Some(ReadyToSwitchOn));
        assert_eq!(State402::from_statusword(0x0023), Some(SwitchedOn));
        assert_eq!(State402::from_statusword(0x1237), Some(OperationEnabled));
        assert_eq!(State402::from_statusword(0x0007), Some(QuickStopActive));
        assert_eq!(State402::from_statusword(0x000F), Some(FaultReactionActive));
        assert_eq!(State402::from_statusword(0x0008), Some(Fault));
        assert_eq!(State402::from_statusword(0x0001), None);
        for s in [
            NotReadyToSwitchOn,
            SwitchOnDisabled,
            ReadyToSwitchOn,
            SwitchedOn,
            OperationEnabled,
            QuickStopActive,
            FaultReactionActive,
            Fault,
        ] {
            assert_eq!(State402::from_statusword(s.statusword_bits()), Some(s));
        }
        assert!(Statusword(0x1027).following_target());
    }

    #[test]
    fn table_and_planner_agree() {
        // Every planned step is a row of the table with the same number, source and command.
        for from in [
            SwitchOnDisabled,
            ReadyToSwitchOn,
            SwitchedOn,
            OperationEnabled,
            QuickStopActive,
        ] {
            for target in [
                Target402::SwitchOnDisabled,
                Target402::ReadyToSwitchOn,
                Target402::SwitchedOn,
                Target402::OperationEnabled,
            ] {
                let mut s = from;
                for _ in 0..4 {
                    match next_step(s, target) {
                        None => break,
                        Some((n, c)) => {
                            let tr = apply(s, c).unwrap();
                            assert_eq!(tr.number, n, "{s:?} -> {target:?}");
                            s = tr.to;
                        }
                    }
                }
                assert_eq!(s, target.state());
            }
        }
        assert_eq!(next_step(Fault, Target402::OperationEnabled), None);
        assert_eq!(apply(Fault, Command::FaultReset).unwrap().number, 15);
        for c in [
            Command::Shutdown,
            Command::SwitchOn,
            Command::EnableOperation,
            Command::DisableVoltage,
            Command::QuickStop,
            Command::FaultReset,
        ] {
            assert_eq!(Command::decode(c.word()), Some(c));
        }
        assert_eq!(OpMode::Cst.supported_bit(), Some(1 << 9));
        assert_eq!(OpMode::from_code(10), OpMode::Cst);
    }
}
