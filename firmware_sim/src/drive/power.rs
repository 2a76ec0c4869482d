//! The CiA 402 side of the drive: the power state machine driven by the controlword, the
//! fault and quick-stop reactions (0x605A, 0x6007), the holding brake and the torque output
//! in cyclic synchronous torque mode.

use super::*;

impl Drive {
    pub(super) fn raise_fault(&mut self, code: u16, mfr: [u8; 5]) {
        self.add_error(code, mfr);
        if !matches!(self.state, State402::Fault | State402::FaultReactionActive) {
            self.enter_fault_reaction();
        }
    }

    pub(super) fn enter_fault_reaction(&mut self) {
        let from_torque = self.torque_permille;
        let was_powered = self.power != Power::Off;
        self.set_state(State402::FaultReactionActive, 13);
        self.close_brake();
        let option = self.od.int(0x605E, 0);
        self.power = if was_powered && option != 0 {
            Power::Ramp {
                from_permille: from_torque,
                t0_us: self.now_us,
            }
        } else {
            Power::Off
        };
    }

    pub(super) fn command(&mut self, cmd: Command) {
        let Some((n, to)) = transition(self.state, cmd) else {
            return;
        };
        if to == State402::OperationEnabled && self.od.int(0x6061, 0) != 10 {
            return; // only CST is simulated: enabling without it is refused
        }
        let from = self.state;
        let torque = self.torque_permille;
        self.set_state(to, n);
        if to == State402::OperationEnabled {
            self.open_brake();
            self.power = Power::Follow;
            self.missed_setpoints = 0;
        } else if from == State402::OperationEnabled {
            self.close_brake();
            if to == State402::QuickStopActive {
                if self.od.int(0x605A, 0) == 0 {
                    self.power = Power::Off;
                    self.set_state(State402::SwitchOnDisabled, 12);
                } else {
                    self.power = Power::Ramp {
                        from_permille: torque,
                        t0_us: self.now_us,
                    };
                }
            } else {
                self.power = Power::Hold { permille: torque };
            }
        } else if to == State402::SwitchOnDisabled && from == State402::QuickStopActive {
            self.power = Power::Off;
        }
    }

    pub(super) fn apply_controlword(&mut self, cw: u16) {
        let rising = cw & 0x80 != 0 && self.prev_cw & 0x80 == 0;
        self.prev_cw = cw;
        match self.state {
            State402::Fault => {
                if rising {
                    let had = !self.errors.is_empty();
                    self.errors.clear();
                    self.od.set_int(0x603F, 0, 0);
                    for c in &mut self.consumers {
                        c.timed_out = false;
                    }
                    if had {
                        self.queue_emcy([0; 8]);
                        self.events.push(DriveEvent::Emcy {
                            t_us: self.now_us,
                            code: 0,
                        });
                    }
                    self.set_state(State402::SwitchOnDisabled, 15);
                }
            }
            State402::FaultReactionActive | State402::NotReadyToSwitchOn => {}
            _ => {
                // Bit 7 clear: every such word decodes to one of the five commands.
                if let (0, Some(cmd)) = (cw & 0x80, Command::decode(cw)) {
                    self.command(cmd);
                }
            }
        }
    }

    pub(super) fn set_state(&mut self, s: State402, number: u8) {
        if self.state != s || number == 0 {
            self.state = s;
            self.events.push(DriveEvent::Transition {
                t_us: self.now_us,
                number,
                to: s,
            });
        }
    }

    pub(super) fn close_brake(&mut self) {
        if !self.brake.closed_cmd {
            let delay = self.od.int(0x2F90, 0) as u64 * 1000;
            self.brake = Brake {
                closed_cmd: true,
                change_at_us: self.now_us + delay,
            };
        }
    }

    pub(super) fn open_brake(&mut self) {
        if self.brake.closed_cmd {
            let delay = self.od.int(0x2F91, 0) as u64 * 1000;
            self.brake = Brake {
                closed_cmd: false,
                change_at_us: self.now_us + delay,
            };
        }
    }

    pub(super) fn torque_limit_permille(&self) -> f64 {
        let rated_ma = self.od.int(0x6075, 0).max(1) as f64;
        let peak = self.params.peak_current_a * 1000.0 / rated_ma * 1000.0;
        (self.od.int(0x6072, 0) as f64)
            .min(self.od.int(0x6073, 0) as f64)
            .min(peak)
    }

    /// Brake timing, automatic transitions and the output torque at `now_us`.
    pub(super) fn update(&mut self) {
        let now = self.now_us;
        let locked = self.brake.locked(now);
        if locked != self.brake_was_locked {
            self.brake_was_locked = locked;
            self.events.push(if locked {
                DriveEvent::BrakeLocked { t_us: now }
            } else {
                DriveEvent::BrakeFreed { t_us: now }
            });
        }
        let limit = self.torque_limit_permille();
        self.limited = false;
        let torque = match self.power {
            Power::Off => 0.0,
            Power::Follow => {
                let target = self.od.int(0x6071, 0) as f64;
                self.limited = target.abs() > limit;
                target.clamp(-limit, limit)
            }
            Power::Hold { permille } => {
                if locked {
                    self.power = Power::Off;
                    0.0
                } else {
                    permille.clamp(-limit, limit)
                }
            }
            Power::Ramp {
                from_permille,
                t0_us,
            } => {
                if locked {
                    self.power = Power::Off;
                    0.0
                } else {
                    let slope = self.od.int(0x6087, 0) as f64;
                    let mag = (from_permille.abs() - slope * (now - t0_us) as f64 * 1e-6).max(0.0);
                    (mag * from_permille.signum()).clamp(-limit, limit)
                }
            }
        };
        self.torque_permille = torque;
        // Automatic transitions once the reaction has finished (power off).
        if self.power == Power::Off {
            match self.state {
                State402::FaultReactionActive => self.set_state(State402::Fault, 14),
                State402::QuickStopActive if (1..=4).contains(&self.od.int(0x605A, 0)) => {
                    self.set_state(State402::SwitchOnDisabled, 12)
                }
                _ => {}
            }
        }
    }
}
