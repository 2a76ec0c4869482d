//! The safety supervisor: a pure state machine, stepped once per cycle.
//!
//! It reads what the cycle observed (feedback complete or not, measurement finite, drive states
//! from the statusword, EMCY, heartbeat timeouts, bus disconnect, joint limits, a stop request)
//! and decides what the cycle sends: the controller's torque, the last torque again (hold), or a
//! quick stop. It owns no clock and does no I/O, so every path is unit-tested by feeding it
//! observations (STYLE.md "time is an argument").
//!
//! Gravity safety (docs/canopen.md "Timing semantics and faults"): zero torque drops the leg, so no
//! path ever commands "torque off". A missed cycle holds the last torque; a fault commands a quick
//! stop, in which the drive ramps its torque down and engages its holding brake; a drive in fault
//! is already disabled with its brake engaged. Reaction latencies are bounded per fault kind; the
//! supervisor records the cycle each fault was detected and the cycle all drives were seen safe.

use uwml_core::math::Vec3;

/// Why the supervisor left normal operation (docs/canopen.md report `kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    /// A drive reported a fault (statusword fault / fault reaction) or sent an EMCY.
    DriveFault,
    /// More than N consecutive cycles without the complete feedback of their SYNC.
    LostFeedback,
    /// The master's heartbeat consumer timed out on a drive.
    LostDriveHeartbeat,
    /// A drive stopped itself because it lost the master's heartbeat (0x6007 reaction, seen as
    /// EMCY 0x8130 or a drive leaving operation enabled on its own).
    LostMasterHeartbeat,
    /// A measurement was not finite after unit conversion.
    NonFinite,
    /// The bus backend reported the connection lost.
    Disconnect,
    /// A joint position or velocity left its configured range.
    Limit,
}

impl FaultKind {
    /// The report name of docs/api.md / docs/canopen.md.
    pub fn as_str(self) -> &'static str {
        match self {
            FaultKind::DriveFault => "drive_fault",
            FaultKind::LostFeedback => "lost_feedback",
            FaultKind::LostDriveHeartbeat => "lost_drive_heartbeat",
            FaultKind::LostMasterHeartbeat => "lost_master_heartbeat",
            FaultKind::NonFinite => "non_finite",
            FaultKind::Disconnect => "disconnect",
            FaultKind::Limit => "limit",
        }
    }

    /// Every kind, in report order.
    pub const ALL: [FaultKind; 7] = [
        FaultKind::DriveFault,
        FaultKind::LostFeedback,
        FaultKind::LostDriveHeartbeat,
        FaultKind::LostMasterHeartbeat,
        FaultKind::NonFinite,
        FaultKind::Disconnect,
        FaultKind::Limit,
    ];

    /// Parse a report name.
    pub fn parse(s: &str) -> Option<FaultKind> {
        FaultKind::ALL.iter().copied().find(|k| k.as_str() == s)
    }
}

/// A drive's power state as decoded from its statusword (CiA 402), reduced to what matters here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriveState {
    /// Not yet known (no statusword seen).
    Unknown,
    /// Operation enabled: follows the target torque.
    OperationEnabled,
    /// Quick stop active: ramping down, brake engaging.
    QuickStopActive,
    /// Fault reaction active or fault: disabled, brake engaged.
    Fault,
    /// Any other state (switch-on disabled, ready, switched on): not driving, brake engaged.
    Disabled,
}

impl DriveState {
    /// Whether the drive holds the leg with its brake (anything but driving or unknown).
    pub fn is_safe(self) -> bool {
        matches!(
            self,
            DriveState::QuickStopActive | DriveState::Fault | DriveState::Disabled
        )
    }
}

/// What the supervisor is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SupervisorState {
    /// Normal operation: the controller's torque goes out.
    Running,
    /// `missed` consecutive cycles (1 ≤ missed ≤ N) without feedback: the last torque is held.
    Holding {
        /// Consecutive missed cycles so far.
        missed: u32,
    },
    /// A fault (or a stop request, `fault = None`) was detected; quick stop commanded, waiting
    /// for every reachable drive to report a safe state.
    Stopping {
        /// The fault, or `None` for a requested stop (SIGINT/SIGTERM, end of run).
        fault: Option<FaultKind>,
    },
    /// Every drive is braked (or unreachable after a disconnect). Final.
    Safe {
        /// The fault, or `None` for a requested stop.
        fault: Option<FaultKind>,
    },
}

impl SupervisorState {
    /// A short name for telemetry.
    pub fn name(self) -> &'static str {
        match self {
            SupervisorState::Running => "running",
            SupervisorState::Holding { .. } => "holding",
            SupervisorState::Stopping { .. } => "stopping",
            SupervisorState::Safe { .. } => "safe",
        }
    }
    /// A small integer code for telemetry: 0 running, 1 holding, 2 stopping, 3 safe.
    pub fn code(self) -> u8 {
        match self {
            SupervisorState::Running => 0,
            SupervisorState::Holding { .. } => 1,
            SupervisorState::Stopping { .. } => 2,
            SupervisorState::Safe { .. } => 3,
        }
    }
}

/// What the supervisor tells the cycle to send (not to be confused with the CiA 402
/// controlword commands, `uwml_canopen::ds402::Command`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SafetyAction {
    /// Step the controller on this cycle's measurement and send its (limited) torque.
    Control,
    /// Do not step the controller; send the last torque again (missed-cycle hold, docs/canopen.md).
    HoldLast,
    /// Send quick stop (controlword 0x02) to every drive, keeping the last torque in the RPDO
    /// so a drive that has not yet switched holds the leg until its brake is engaged.
    QuickStop,
    /// Nothing can be sent (bus disconnected): the drives stop themselves on their own clocks.
    None,
}

/// The old name of [`SafetyAction`].
#[deprecated(note = "renamed `SafetyAction` (`Command` is the CiA 402 controlword's)")]
pub type Command = SafetyAction;

/// The supervisor's parameters (validated by the configuration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorParams {
    /// N: consecutive missed cycles held before the "lost feedback" fault.
    pub missed_tolerance: u32,
    /// Lower joint limits [rad].
    pub q_min: Vec3,
    /// Upper joint limits [rad].
    pub q_max: Vec3,
    /// Joint speed limits |q̇| [rad/s].
    pub dq_max: Vec3,
}

/// One cycle's observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// Cycle index k (SYNC k).
    pub cycle: u64,
    /// Every drive's TPDO1 of SYNC k arrived before the deadline.
    pub feedback_complete: bool,
    /// No drive delivered any TPDO1 this cycle (total silence: the drives' connection is gone).
    pub feedback_none: bool,
    /// The RPDOs of the previous cycle left too late to precede this SYNC (counts as missed).
    pub late_send: bool,
    /// The converted measurement (q, q̇) is finite (meaningful only with `feedback_complete`).
    pub finite: bool,
    /// Measured joint position [rad] (meaningful only with `feedback_complete` and `finite`).
    pub q: Vec3,
    /// Measured joint velocity [rad/s].
    pub dq: Vec3,
    /// Each drive's last decoded statusword.
    pub drives: [DriveState; 3],
    /// An EMCY this cycle (node id, error code), code 0 (reset) excluded by the caller.
    pub emcy: Option<(u8, u16)>,
    /// A heartbeat-consumer timeout this cycle (node id).
    pub heartbeat_lost: Option<u8>,
    /// The bus backend reported the connection lost.
    pub disconnected: bool,
    /// A stop was requested (signal, end of run).
    pub stop_requested: bool,
}

impl Observation {
    /// A nominal observation at cycle `cycle`: feedback complete, finite, all drives enabled.
    pub fn nominal(cycle: u64, q: Vec3, dq: Vec3) -> Observation {
        Observation {
            cycle,
            feedback_complete: true,
            feedback_none: false,
            late_send: false,
            finite: true,
            q,
            dq,
            drives: [DriveState::OperationEnabled; 3],
            emcy: None,
            heartbeat_lost: None,
            disconnected: false,
            stop_requested: false,
        }
    }
}

/// A fault as recorded for the report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FaultRecord {
    /// The kind.
    pub kind: FaultKind,
    /// The node concerned, if one.
    pub node: Option<u8>,
    /// Cycle at which the supervisor detected it and commanded the reaction.
    pub detected_cycle: u64,
    /// Cycle at which every reachable drive was seen in a safe state (`None` while waiting, or
    /// never observable after a disconnect).
    pub safe_cycle: Option<u64>,
    /// Extra detail: the EMCY code, or the joint (1–3) of a limit / non-finite fault.
    pub detail: u32,
}

/// EMCY error code of a heartbeat (life guard) event (CiA 301, 0x8130): the master's table.
pub const EMCY_HEARTBEAT: u16 = uwml_canopen::emcy::codes::HEARTBEAT;

/// Whether an EMCY code reports a recoverable communication condition rather than a drive
/// fault: the 0x81xx class (CAN overrun 0x8110, error passive 0x8120, bus-off recovered 0x8140,
/// generic communication 0x8100). Those are warnings: the drive keeps operating, and if it does
/// stop, its statusword (fault, quick stop) triggers the reaction. 0x8130 (heartbeat / life
/// guard) is not in the class: it means the drive lost the master and stopped.
pub fn emcy_is_warning(code: u16) -> bool {
    code & 0xFF00 == uwml_canopen::emcy::codes::COMMUNICATION && code != EMCY_HEARTBEAT
}

/// The supervisor: parameters plus its small state. Allocation-free, never fails.
#[derive(Clone, Debug)]
pub struct Supervisor {
    params: SupervisorParams,
    state: SupervisorState,
    fault: Option<FaultRecord>,
    stop_cycle: Option<u64>,
    max_missed_run: u32,
    /// Consecutive missed cycles up to now, in every state (the fault ends control, not the
    /// count: a lost bus misses every cycle of the hold after the stop too).
    missed_streak: u32,
    missed_total: u64,
    silent_run: u32,
    bus_gone: bool,
    /// Per drive (node 1–3), the last communication-class EMCY (0x81xx warning) it sent, 0 =
    /// none: the cause a drive that then stops itself reports (0x8100 SYNC loss, ...).
    comm_emcy: [u16; 3],
}

impl Supervisor {
    /// A supervisor in `Running`.
    pub fn new(params: SupervisorParams) -> Supervisor {
        Supervisor {
            params,
            state: SupervisorState::Running,
            fault: None,
            stop_cycle: None,
            max_missed_run: 0,
            missed_streak: 0,
            missed_total: 0,
            silent_run: 0,
            bus_gone: false,
            comm_emcy: [0; 3],
        }
    }

    /// The parameters.
    pub fn params(&self) -> &SupervisorParams {
        &self.params
    }
    /// The current state.
    pub fn state(&self) -> SupervisorState {
        self.state
    }
    /// The first fault, if any (later ones are consequences and are not recorded).
    pub fn fault(&self) -> Option<FaultRecord> {
        self.fault
    }
    /// Total missed cycles seen.
    pub fn missed_total(&self) -> u64 {
        self.missed_total
    }
    /// The longest run of consecutive missed cycles.
    pub fn max_missed_run(&self) -> u32 {
        self.max_missed_run
    }
    /// Cycle at which a requested stop was commanded.
    pub fn stop_cycle(&self) -> Option<u64> {
        self.stop_cycle
    }
    /// Whether the bus backend reported the connection lost (nothing can be sent).
    pub fn bus_gone(&self) -> bool {
        self.bus_gone
    }
    /// Whether the loop may end: safe, or stopping and every drive braked.
    pub fn is_final(&self) -> bool {
        matches!(self.state, SupervisorState::Safe { .. })
    }

    fn raise(
        &mut self,
        kind: FaultKind,
        node: Option<u8>,
        detail: u32,
        cycle: u64,
    ) -> SafetyAction {
        if self.fault.is_none() {
            self.fault = Some(FaultRecord {
                kind,
                node,
                detected_cycle: cycle,
                safe_cycle: None,
                detail,
            });
        }
        if kind == FaultKind::Disconnect && self.bus_gone {
            // Nothing reaches the drives any more; their own SYNC/heartbeat timeouts stop them.
            self.state = SupervisorState::Safe { fault: Some(kind) };
            return SafetyAction::None;
        }
        self.state = SupervisorState::Stopping { fault: Some(kind) };
        SafetyAction::QuickStop
    }

    /// Step once: decide this cycle's command from its observation.
    pub fn step(&mut self, o: &Observation) -> SafetyAction {
        let missed = !o.feedback_complete || o.late_send;
        if missed {
            self.missed_total += 1;
            self.missed_streak = self.missed_streak.saturating_add(1);
            self.max_missed_run = self.max_missed_run.max(self.missed_streak);
        } else {
            self.missed_streak = 0;
        }
        self.silent_run = if o.feedback_none {
            self.silent_run + 1
        } else {
            0
        };
        self.bus_gone |= o.disconnected;
        if let Some((node, code)) = o.emcy.filter(|&(_, c)| emcy_is_warning(c)) {
            if let Some(slot) = self.comm_emcy.get_mut(usize::from(node).wrapping_sub(1)) {
                *slot = code;
            }
        }
        match self.state {
            SupervisorState::Safe { .. } => {
                if self.fault.map(|f| f.kind) == Some(FaultKind::Disconnect) || o.disconnected {
                    SafetyAction::None
                } else {
                    // Keep commanding quick stop: a drive that recovers must not re-enable.
                    SafetyAction::QuickStop
                }
            }
            SupervisorState::Stopping { fault } => {
                if o.disconnected {
                    self.state = SupervisorState::Safe { fault };
                    return SafetyAction::None;
                }
                if o.drives.iter().all(|d| d.is_safe()) {
                    if let Some(f) = self.fault.as_mut() {
                        f.safe_cycle.get_or_insert(o.cycle);
                    }
                    self.state = SupervisorState::Safe { fault };
                }
                SafetyAction::QuickStop
            }
            SupervisorState::Running | SupervisorState::Holding { .. } => {
                self.step_active(o, missed)
            }
        }
    }

    fn step_active(&mut self, o: &Observation, missed: bool) -> SafetyAction {
        let k = o.cycle;
        // Order: the most direct evidence first, so the report names the cause, not a
        // consequence (a drive fault also stops its TPDOs from making sense).
        if o.disconnected {
            return self.raise(FaultKind::Disconnect, None, 0, k);
        }
        if let Some((node, code)) = o.emcy.filter(|&(_, c)| !emcy_is_warning(c)) {
            let kind = if code == EMCY_HEARTBEAT {
                FaultKind::LostMasterHeartbeat
            } else {
                FaultKind::DriveFault
            };
            return self.raise(kind, Some(node), u32::from(code), k);
        }
        for (i, d) in o.drives.iter().enumerate() {
            match d {
                DriveState::Fault => {
                    return self.raise(FaultKind::DriveFault, Some(i as u8 + 1), 0, k)
                }
                // A drive that quick-stopped or disabled itself without being told: the drive's
                // own supervision (0x6007, loss of the master's heartbeat or SYNC) acted. The
                // detail is the communication EMCY it sent before (e.g. 0x8100 for a SYNC loss),
                // 0 if none arrived.
                DriveState::QuickStopActive | DriveState::Disabled => {
                    let cause = u32::from(self.comm_emcy[i]);
                    return self.raise(FaultKind::LostMasterHeartbeat, Some(i as u8 + 1), cause, k);
                }
                DriveState::OperationEnabled | DriveState::Unknown => {}
            }
        }
        if let Some(node) = o.heartbeat_lost {
            return self.raise(FaultKind::LostDriveHeartbeat, Some(node), 0, k);
        }
        if o.stop_requested {
            self.stop_cycle.get_or_insert(k);
            self.state = SupervisorState::Stopping { fault: None };
            return SafetyAction::QuickStop;
        }
        if missed {
            let run = match self.state {
                SupervisorState::Holding { missed } => missed + 1,
                _ => 1,
            };
            if run > self.params.missed_tolerance {
                // Every drive silent for the whole run: the drives' side of the bus is gone
                // (cable, hub); otherwise one drive's feedback is lost.
                let kind = if self.silent_run >= run {
                    FaultKind::Disconnect
                } else {
                    FaultKind::LostFeedback
                };
                return self.raise(kind, None, run, k);
            }
            self.state = SupervisorState::Holding { missed: run };
            return SafetyAction::HoldLast;
        }
        if !o.finite {
            // The report names the joint (1–3) whose converted q or q̇ is not finite, as it does
            // for a limit (0 only if the flag was set without a non-finite q or q̇).
            let joint = (0..3)
                .find(|&j| !(o.q[j].is_finite() && o.dq[j].is_finite()))
                .map_or(0, |j| j as u32 + 1);
            return self.raise(FaultKind::NonFinite, None, joint, k);
        }
        for j in 0..3 {
            let (q, dq) = (o.q[j], o.dq[j]);
            if q < self.params.q_min[j]
                || q > self.params.q_max[j]
                || dq.abs() > self.params.dq_max[j]
            {
                return self.raise(FaultKind::Limit, None, j as u32 + 1, k);
            }
        }
        self.state = SupervisorState::Running;
        SafetyAction::Control
    }
}

/// Latency bound of docs/canopen.md for a fault kind, in cycles counted from injection.
/// `n` is the missed-cycle tolerance, `consumer_cycles` the heartbeat consumer time in cycles.
pub fn latency_bound_cycles(kind: FaultKind, n: u32, consumer_cycles: u32) -> u32 {
    match kind {
        FaultKind::DriveFault => 3,
        FaultKind::LostFeedback | FaultKind::Disconnect => n + 3,
        FaultKind::LostDriveHeartbeat => consumer_cycles + 3,
        FaultKind::LostMasterHeartbeat => consumer_cycles + 1,
        FaultKind::NonFinite => 1,
        FaultKind::Limit => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SupervisorParams {
        SupervisorParams {
            missed_tolerance: 3,
            q_min: [-1.0; 3],
            q_max: [1.0; 3],
            dq_max: [5.0; 3],
        }
    }
    fn nominal(k: u64) -> Observation {
        Observation::nominal(k, [0.1, 0.2, -0.3], [0.0; 3])
    }

    #[test]
    fn nominal_cycles_control() {
        let mut s = Supervisor::new(params());
        for k in 0..100 {
            assert_eq!(s.step(&nominal(k)), SafetyAction::Control);
        }
        assert_eq!(s.state(), SupervisorState::Running);
        assert!(s.fault().is_none());
    }

    #[test]
    fn missed_cycles_hold_up_to_n_then_lost_feedback() {
        let mut s = Supervisor::new(params());
        s.step(&nominal(0));
        for k in 1..=3 {
            let o = Observation {
                feedback_complete: false,
                ..nominal(k)
            };
            assert_eq!(s.step(&o), SafetyAction::HoldLast, "cycle {k}");
            assert_eq!(s.state(), SupervisorState::Holding { missed: k as u32 });
        }
        let o = Observation {
            feedback_complete: false,
            ..nominal(4)
        };
        assert_eq!(s.step(&o), SafetyAction::QuickStop);
        let f = s.fault().unwrap();
        assert_eq!(f.kind, FaultKind::LostFeedback);
        assert_eq!(f.detected_cycle, 4);
        // Stopping until every drive reports safe.
        assert_eq!(s.step(&nominal(5)), SafetyAction::QuickStop);
        let safe = Observation {
            drives: [DriveState::QuickStopActive; 3],
            ..nominal(6)
        };
        assert_eq!(s.step(&safe), SafetyAction::QuickStop);
        assert_eq!(
            s.state(),
            SupervisorState::Safe {
                fault: Some(FaultKind::LostFeedback)
            }
        );
        assert_eq!(s.fault().unwrap().safe_cycle, Some(6));
        assert!(s.is_final());
    }

    #[test]
    fn a_good_cycle_resets_the_missed_run() {
        let mut s = Supervisor::new(params());
        for round in 0..10u64 {
            for i in 0..3 {
                let o = Observation {
                    feedback_complete: false,
                    ..nominal(round * 4 + i)
                };
                assert_eq!(s.step(&o), SafetyAction::HoldLast);
            }
            assert_eq!(s.step(&nominal(round * 4 + 3)), SafetyAction::Control);
        }
        assert!(s.fault().is_none());
        assert_eq!(s.missed_total(), 30);
        assert_eq!(s.max_missed_run(), 3);
    }

    /// The longest run counts the missed cycles after the fault as well (seen: 2004 missed in a
    /// row after a lost bus reported as 4, the N + 1 before the fault).
    #[test]
    fn the_longest_missed_run_goes_on_after_the_fault() {
        let mut s = Supervisor::new(params());
        for k in 0..2004u64 {
            let o = Observation {
                feedback_complete: false,
                ..nominal(k)
            };
            s.step(&o);
        }
        assert!(s.fault().is_some());
        assert_eq!(s.missed_total(), 2004);
        assert_eq!(s.max_missed_run(), 2004);
        s.step(&nominal(2004));
        assert_eq!(s.max_missed_run(), 2004);
    }

    #[test]
    fn late_send_counts_as_missed() {
        let mut s = Supervisor::new(SupervisorParams {
            missed_tolerance: 0,
            ..params()
        });
        let o = Observation {
            late_send: true,
            ..nominal(7)
        };
        assert_eq!(s.step(&o), SafetyAction::QuickStop);
        assert_eq!(s.fault().unwrap().kind, FaultKind::LostFeedback);
    }

    #[test]
    fn non_finite_stops_in_the_same_cycle() {
        let mut s = Supervisor::new(params());
        s.step(&nominal(0));
        let o = Observation {
            finite: false,
            ..nominal(1)
        };
        assert_eq!(s.step(&o), SafetyAction::QuickStop);
        assert_eq!(s.fault().unwrap().kind, FaultKind::NonFinite);
        assert_eq!(s.fault().unwrap().detected_cycle, 1);
    }

    #[test]
    fn non_finite_names_the_joint() {
        // The fault soak found detail 0 here while the report documents the joint (1–3).
        for j in 0..3 {
            let mut s = Supervisor::new(params());
            s.step(&nominal(0));
            let mut o = Observation {
                finite: false,
                ..nominal(1)
            };
            if j == 2 {
                o.dq[j] = f64::INFINITY;
            } else {
                o.q[j] = f64::NAN;
            }
            assert_eq!(s.step(&o), SafetyAction::QuickStop);
            assert_eq!(s.fault().unwrap().kind, FaultKind::NonFinite);
            assert_eq!(s.fault().unwrap().detail, j as u32 + 1);
        }
    }

    #[test]
    fn emcy_and_drive_fault() {
        let mut s = Supervisor::new(params());
        let o = Observation {
            emcy: Some((2, 0x2310)),
            ..nominal(10)
        };
        assert_eq!(s.step(&o), SafetyAction::QuickStop);
        let f = s.fault().unwrap();
        assert_eq!(
            (f.kind, f.node, f.detail),
            (FaultKind::DriveFault, Some(2), 0x2310)
        );

        let mut s = Supervisor::new(params());
        let mut d = [DriveState::OperationEnabled; 3];
        d[2] = DriveState::Fault;
        assert_eq!(
            s.step(&Observation {
                drives: d,
                ..nominal(3)
            }),
            SafetyAction::QuickStop
        );
        assert_eq!(s.fault().unwrap().node, Some(3));
        // The other drives are still enabled: not yet safe.
        assert!(!s.is_final());
        assert_eq!(
            s.step(&Observation {
                drives: [
                    DriveState::QuickStopActive,
                    DriveState::Disabled,
                    DriveState::Fault
                ],
                ..nominal(4)
            }),
            SafetyAction::QuickStop
        );
        assert!(s.is_final());
    }

    #[test]
    fn communication_warnings_are_not_faults() {
        let mut s = Supervisor::new(params());
        for code in [0x8100u16, 0x8110, 0x8120, 0x8140] {
            assert_eq!(
                s.step(&Observation {
                    emcy: Some((1, code)),
                    ..nominal(1)
                }),
                SafetyAction::Control
            );
        }
        assert!(s.fault().is_none());
        assert!(!emcy_is_warning(0x8130));
        assert!(!emcy_is_warning(0x2310));
    }

    #[test]
    fn heartbeat_faults() {
        let mut s = Supervisor::new(params());
        assert_eq!(
            s.step(&Observation {
                heartbeat_lost: Some(1),
                ..nominal(5)
            }),
            SafetyAction::QuickStop
        );
        assert_eq!(s.fault().unwrap().kind, FaultKind::LostDriveHeartbeat);

        let mut s = Supervisor::new(params());
        assert_eq!(
            s.step(&Observation {
                emcy: Some((3, EMCY_HEARTBEAT)),
                ..nominal(5)
            }),
            SafetyAction::QuickStop
        );
        assert_eq!(s.fault().unwrap().kind, FaultKind::LostMasterHeartbeat);

        // A drive that quick-stops by itself.
        let mut s = Supervisor::new(params());
        let mut d = [DriveState::OperationEnabled; 3];
        d[0] = DriveState::QuickStopActive;
        s.step(&Observation {
            drives: d,
            ..nominal(9)
        });
        assert_eq!(s.fault().unwrap().kind, FaultKind::LostMasterHeartbeat);
        assert_eq!(s.fault().unwrap().node, Some(1));
        assert_eq!(s.fault().unwrap().detail, 0, "no EMCY told the cause");

        // A drive that lost SYNC: its communication EMCY (a warning, no reaction by itself)
        // arrives first, then its statusword shows the quick stop; the fault names the cause.
        let mut s = Supervisor::new(params());
        let c = s.step(&Observation {
            emcy: Some((2, 0x8100)),
            ..nominal(9)
        });
        assert_eq!(
            c,
            SafetyAction::Control,
            "a warning alone does not stop the leg"
        );
        assert!(s.fault().is_none());
        let mut d = [DriveState::OperationEnabled; 3];
        d[1] = DriveState::QuickStopActive;
        s.step(&Observation {
            drives: d,
            ..nominal(10)
        });
        let f = s.fault().unwrap();
        assert_eq!(
            (f.kind, f.node, f.detail),
            (FaultKind::LostMasterHeartbeat, Some(2), 0x8100)
        );
        // Another node's EMCY is not this drive's cause.
        let mut s = Supervisor::new(params());
        s.step(&Observation {
            emcy: Some((3, 0x8100)),
            ..nominal(9)
        });
        s.step(&Observation {
            drives: d,
            ..nominal(10)
        });
        assert_eq!(s.fault().unwrap().detail, 0);
    }

    #[test]
    fn disconnect_is_final_and_sends_nothing() {
        let mut s = Supervisor::new(params());
        assert_eq!(
            s.step(&Observation {
                disconnected: true,
                ..nominal(2)
            }),
            SafetyAction::None
        );
        assert!(s.is_final());
        assert_eq!(s.step(&nominal(3)), SafetyAction::None);
        assert_eq!(s.fault().unwrap().kind, FaultKind::Disconnect);
    }

    #[test]
    fn total_silence_beyond_n_is_a_disconnect_with_quick_stop() {
        let mut s = Supervisor::new(params());
        s.step(&nominal(0));
        for k in 1..=4 {
            let o = Observation {
                feedback_complete: false,
                feedback_none: true,
                ..nominal(k)
            };
            let c = s.step(&o);
            if k < 4 {
                assert_eq!(c, SafetyAction::HoldLast);
            } else {
                // The master's own bus still works: it commands the quick stop anyway.
                assert_eq!(c, SafetyAction::QuickStop);
            }
        }
        assert_eq!(s.fault().unwrap().kind, FaultKind::Disconnect);
        assert!(!s.is_final());
    }

    #[test]
    fn limits() {
        let mut s = Supervisor::new(params());
        s.step(&Observation {
            q: [0.0, 1.2, 0.0],
            ..nominal(0)
        });
        let f = s.fault().unwrap();
        assert_eq!((f.kind, f.detail), (FaultKind::Limit, 2));
        let mut s = Supervisor::new(params());
        s.step(&Observation {
            dq: [0.0, 0.0, -6.0],
            ..nominal(0)
        });
        assert_eq!(s.fault().unwrap().detail, 3);
    }

    #[test]
    fn stop_request_is_not_a_fault() {
        let mut s = Supervisor::new(params());
        assert_eq!(
            s.step(&Observation {
                stop_requested: true,
                ..nominal(8)
            }),
            SafetyAction::QuickStop
        );
        assert!(s.fault().is_none());
        assert_eq!(s.stop_cycle(), Some(8));
        s.step(&Observation {
            drives: [DriveState::Disabled; 3],
            ..nominal(9)
        });
        assert_eq!(s.state(), SupervisorState::Safe { fault: None });
    }

    #[test]
    fn only_the_first_fault_is_recorded_and_safe_stays_safe() {
        let mut s = Supervisor::new(params());
        s.step(&Observation {
            heartbeat_lost: Some(2),
            ..nominal(1)
        });
        s.step(&Observation {
            emcy: Some((1, 0x3210)),
            ..nominal(2)
        });
        assert_eq!(s.fault().unwrap().kind, FaultKind::LostDriveHeartbeat);
        s.step(&Observation {
            drives: [DriveState::Fault; 3],
            ..nominal(3)
        });
        for k in 4..50 {
            assert_eq!(s.step(&nominal(k)), SafetyAction::QuickStop);
            assert!(s.is_final());
        }
    }

    #[test]
    fn bounds() {
        assert_eq!(latency_bound_cycles(FaultKind::LostFeedback, 3, 0), 6);
        assert_eq!(
            latency_bound_cycles(FaultKind::LostDriveHeartbeat, 3, 300),
            303
        );
        assert_eq!(latency_bound_cycles(FaultKind::NonFinite, 3, 300), 1);
        for k in FaultKind::ALL {
            assert_eq!(FaultKind::parse(k.as_str()), Some(k));
        }
    }
}
