//! The master's side of one drive's CiA 402 power state machine: it turns explicit requests
//! (enable, disable, quick stop, fault reset) into one controlword per cycle, following the
//! transition table of [`crate::ds402`], with a deadline on every request.
//!
//! Nothing happens unasked: without a request the controlword *holds* the present state
//! ([`ds402::hold_command`]); a request is cancelled (and reported) when the drive leaves the
//! path on its own (fault, quick stop), so a drive that faulted is never re-enabled by a stale
//! request; a fault reset is a single rising edge of bit 7 (one cycle 0x00, then 0x80).

use crate::ds402::{self, Command, State402, Target402};

/// Something the controller reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ds402Event {
    /// The statusword's state changed.
    StateChanged {
        /// Before (`None` = unknown / undefined pattern).
        from: Option<State402>,
        /// After.
        to: Option<State402>,
        /// The statusword received.
        statusword: u16,
    },
    /// A request reached its target state.
    Reached(State402),
    /// A request did not reach its target before its deadline; it is cancelled.
    Timeout {
        /// Requested.
        target: Target402,
        /// Where the drive is.
        state: Option<State402>,
    },
    /// A request was cancelled because the drive left the path on its own.
    Interrupted {
        /// Requested.
        target: Target402,
        /// Where the drive went.
        state: Option<State402>,
    },
    /// The fault reset edge was sent and the drive left Fault (transition 15).
    FaultCleared,
    /// The fault reset did not clear the fault before its deadline.
    FaultResetTimeout,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reset {
    Idle,
    /// Send one controlword with bit 7 clear (so the next one is a rising edge).
    Low {
        deadline_us: u64,
    },
    /// Send 0x80 until the drive leaves Fault.
    High {
        deadline_us: u64,
    },
}

/// Per-drive CiA 402 controller (state only; no clock, no I/O).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Drive402 {
    statusword: Option<u16>,
    state: Option<State402>,
    request: Option<(Target402, u64)>,
    quick_stop: bool,
    reset: Reset,
    last_word: u16,
    last_transition: Option<u8>,
}

impl Default for Drive402 {
    fn default() -> Self {
        Drive402 {
            statusword: None,
            state: None,
            request: None,
            quick_stop: false,
            reset: Reset::Idle,
            last_word: 0,
            last_transition: None,
        }
    }
}

impl Drive402 {
    /// Unknown state, no request.
    pub fn new() -> Self {
        Self::default()
    }

    /// Last decoded state.
    pub fn state(&self) -> Option<State402> {
        self.state
    }

    /// Last statusword.
    pub fn statusword(&self) -> Option<u16> {
        self.statusword
    }

    /// The outstanding request and its deadline [µs].
    pub fn request(&self) -> Option<(Target402, u64)> {
        self.request
    }

    /// Whether a fault reset is in progress.
    pub fn resetting(&self) -> bool {
        self.reset != Reset::Idle
    }

    /// The last controlword produced and the transition number it commands (if any).
    pub fn last_controlword(&self) -> (u16, Option<u8>) {
        (self.last_word, self.last_transition)
    }

    /// Ask for `target` by `now_us + timeout_us`. Clears a quick stop request.
    pub fn request_state(&mut self, target: Target402, now_us: u64, timeout_us: u64) {
        self.quick_stop = false;
        self.request = Some((target, now_us.saturating_add(timeout_us)));
    }

    /// Drop any request; from now on the controlword holds the present state.
    pub fn cancel(&mut self) {
        self.request = None;
    }

    /// Quick stop (transition 11 from operation enabled; 7/10 below it). Held until the next
    /// request.
    pub fn request_quick_stop(&mut self) {
        self.request = None;
        self.quick_stop = true;
    }

    /// Start an edge-triggered fault reset; `false` (nothing done) unless the drive is in Fault.
    pub fn request_fault_reset(&mut self, now_us: u64, timeout_us: u64) -> bool {
        if self.state != Some(State402::Fault) || self.reset != Reset::Idle {
            return false;
        }
        self.request = None;
        self.reset = Reset::Low {
            deadline_us: now_us.saturating_add(timeout_us),
        };
        true
    }

    /// A statusword arrived (TPDO or SDO). Returns what it changed.
    pub fn on_statusword(&mut self, sw: u16, mut emit: impl FnMut(Ds402Event)) {
        let to = State402::from_statusword(sw);
        let from = self.state;
        self.statusword = Some(sw);
        if to == from {
            return;
        }
        self.state = to;
        emit(Ds402Event::StateChanged {
            from,
            to,
            statusword: sw,
        });
        if let Reset::High { .. } | Reset::Low { .. } = self.reset {
            if to != Some(State402::Fault) && to != Some(State402::FaultReactionActive) {
                self.reset = Reset::Idle;
                emit(Ds402Event::FaultCleared);
            }
        }
        if let Some((target, _)) = self.request {
            let off_path = matches!(
                to,
                None | Some(
                    State402::Fault
                        | State402::FaultReactionActive
                        | State402::QuickStopActive
                        | State402::NotReadyToSwitchOn
                )
            );
            if to == Some(target.state()) {
                self.request = None;
                emit(Ds402Event::Reached(target.state()));
            } else if off_path {
                self.request = None;
                emit(Ds402Event::Interrupted { target, state: to });
            }
        }
    }

    /// Check deadlines.
    pub fn poll(&mut self, now_us: u64, mut emit: impl FnMut(Ds402Event)) {
        if let Some((target, deadline)) = self.request {
            if now_us >= deadline {
                self.request = None;
                emit(Ds402Event::Timeout {
                    target,
                    state: self.state,
                });
            }
        }
        match self.reset {
            Reset::Low { deadline_us } | Reset::High { deadline_us } if now_us >= deadline_us => {
                self.reset = Reset::Idle;
                emit(Ds402Event::FaultResetTimeout);
            }
            _ => {}
        }
    }

    /// The controlword for this cycle (advances the fault reset edge).
    pub fn controlword(&mut self) -> u16 {
        let (cmd, transition) = self.next_command();
        self.last_word = cmd.word();
        self.last_transition = transition;
        self.last_word
    }

    fn next_command(&mut self) -> (Command, Option<u8>) {
        match self.reset {
            Reset::Low { deadline_us } => {
                self.reset = Reset::High { deadline_us };
                return (Command::DisableVoltage, None);
            }
            Reset::High { .. } => return (Command::FaultReset, Some(15)),
            Reset::Idle => {}
        }
        let Some(state) = self.state else {
            // Unknown state: the safe word (no transition raises the power state).
            return (Command::DisableVoltage, None);
        };
        if self.quick_stop {
            return match state {
                State402::OperationEnabled => (Command::QuickStop, Some(11)),
                State402::SwitchedOn => (Command::QuickStop, Some(10)),
                State402::ReadyToSwitchOn => (Command::QuickStop, Some(7)),
                State402::QuickStopActive => (Command::QuickStop, None),
                s => (ds402::hold_command(s), None),
            };
        }
        if let Some((target, _)) = self.request {
            if let Some((n, c)) = ds402::next_step(state, target) {
                return (c, Some(n));
            }
        }
        (ds402::hold_command(state), None)
    }

    /// Whether the drive follows the target torque now (operation enabled and we are not
    /// commanding it out of there); otherwise the master sends target torque 0.
    pub fn torque_allowed(&self) -> bool {
        self.state == Some(State402::OperationEnabled)
            && self.last_word == Command::EnableOperation.word()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sw(d: &mut Drive402, s: State402) -> Vec<Ds402Event> {
        let mut v = Vec::new();
        d.on_statusword(s.statusword_bits(), |e| v.push(e));
        v
    }

    #[test]
    fn holds_without_request_and_times_out_explicitly() {
        let mut d = Drive402::new();
        assert_eq!(d.controlword(), 0x0000); // unknown state: the safe word
        sw(&mut d, State402::OperationEnabled);
        assert_eq!(d.controlword(), 0x000F); // hold, no change unasked
        sw(&mut d, State402::SwitchOnDisabled);
        assert_eq!(d.controlword(), 0x0000);
        d.request_state(Target402::OperationEnabled, 0, 50_000);
        assert_eq!((d.controlword(), d.last_controlword().1), (0x0006, Some(2)));
        let mut ev = Vec::new();
        d.poll(49_999, |e| ev.push(e));
        assert!(ev.is_empty());
        d.poll(50_000, |e| ev.push(e));
        assert_eq!(
            ev,
            vec![Ds402Event::Timeout {
                target: Target402::OperationEnabled,
                state: Some(State402::SwitchOnDisabled)
            }]
        );
        assert_eq!(d.controlword(), 0x0000);
    }

    #[test]
    fn fault_interrupts_request_and_reset_is_an_edge() {
        let mut d = Drive402::new();
        sw(&mut d, State402::SwitchedOn);
        d.request_state(Target402::OperationEnabled, 0, 1_000_000);
        let ev = sw(&mut d, State402::Fault);
        assert!(ev.contains(&Ds402Event::Interrupted {
            target: Target402::OperationEnabled,
            state: Some(State402::Fault)
        }));
        assert_eq!(d.request(), None);
        assert_eq!(d.controlword(), 0x0000);
        assert!(d.request_fault_reset(0, 100_000));
        assert!(!d.request_fault_reset(0, 100_000)); // one at a time
        assert_eq!(d.controlword(), 0x0000); // bit 7 low first
        assert_eq!(
            (d.controlword(), d.last_controlword().1),
            (0x0080, Some(15))
        );
        assert_eq!(d.controlword(), 0x0080);
        let ev = sw(&mut d, State402::SwitchOnDisabled);
        assert!(ev.contains(&Ds402Event::FaultCleared));
        assert_eq!(d.controlword(), 0x0000); // not re-enabled
                                             // Fault reset that does not clear in time.
        sw(&mut d, State402::Fault);
        d.request_fault_reset(0, 10);
        let mut ev = Vec::new();
        d.poll(10, |e| ev.push(e));
        assert_eq!(ev, vec![Ds402Event::FaultResetTimeout]);
    }

    #[test]
    fn quick_stop_transitions() {
        let mut d = Drive402::new();
        sw(&mut d, State402::OperationEnabled);
        d.request_quick_stop();
        assert_eq!(
            (d.controlword(), d.last_controlword().1),
            (0x0002, Some(11))
        );
        sw(&mut d, State402::QuickStopActive);
        assert_eq!(d.controlword(), 0x0002);
        assert!(!d.torque_allowed());
        // Leaving quick stop only on the caller's request: 16 back to operation enabled.
        d.request_state(Target402::OperationEnabled, 0, 1000);
        assert_eq!(
            (d.controlword(), d.last_controlword().1),
            (0x000F, Some(16))
        );
        d.request_state(Target402::SwitchOnDisabled, 0, 1000);
        assert_eq!(
            (d.controlword(), d.last_controlword().1),
            (0x0000, Some(12))
        );
    }
}
