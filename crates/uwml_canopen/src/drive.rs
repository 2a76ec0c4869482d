//! Validated drive configuration as plain data (`Copy`): node id, PDO layout, torque and
//! position scaling, heartbeat times, 402 reaction codes, the missed-cycle tolerance. The TOML
//! front end is [`crate::config`]; these types are what the master takes.

use crate::cob::NodeId;
use crate::ds402::objects as obj;
use crate::pdo::{self, MapEntry, PdoComm, PdoDir, PdoMapping};

/// Most drives one master serves (three joints; one spare).
pub const MAX_DRIVES: usize = 4;

/// One PDO of the layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PdoSpec {
    /// `false` = the PDO is disabled (COB-ID bit 31 set, mapping count 0).
    pub enabled: bool,
    /// COB-ID; `None` = the predefined one for the node.
    pub cob_id: Option<u32>,
    /// Transmission type: 1 = every SYNC, 254/255 = event-driven.
    pub transmission_type: u8,
    /// Inhibit time [×100 µs] (TPDO; event-driven ones need it on a busy bus).
    pub inhibit_100us: Option<u16>,
    /// Event timer [ms].
    pub event_timer_ms: Option<u16>,
    /// Mapped objects.
    pub mapping: PdoMapping,
}

impl PdoSpec {
    /// A disabled PDO.
    pub const DISABLED: PdoSpec = PdoSpec {
        enabled: false,
        cob_id: None,
        transmission_type: 255,
        inhibit_100us: None,
        event_timer_ms: None,
        mapping: PdoMapping::EMPTY,
    };

    /// The COB-ID for `node`.
    pub fn cob_id_for(&self, dir: PdoDir, num: u8, node: NodeId) -> u32 {
        self.cob_id
            .unwrap_or_else(|| pdo::default_cob_id(dir, num, node).unwrap_or(0) & 0x7FF)
    }

    /// Communication parameters for the remap of PDO `num` of `node` (`None` when disabled).
    pub fn comm_for(&self, dir: PdoDir, num: u8, node: NodeId) -> Option<PdoComm> {
        self.enabled.then(|| PdoComm {
            cob_id: self.cob_id_for(dir, num, node),
            transmission_type: self.transmission_type,
            inhibit_100us: if dir == PdoDir::Tpdo {
                self.inhibit_100us
            } else {
                None
            },
            event_timer_ms: self.event_timer_ms,
        })
    }
}

/// The PDO layout of one drive: RPDO1–4 and TPDO1–4.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PdoLayout {
    /// RPDO1..4 (index 0..3).
    pub rpdo: [PdoSpec; 4],
    /// TPDO1..4 (index 0..3).
    pub tpdo: [PdoSpec; 4],
}

impl Default for PdoLayout {
    /// The default of docs/canopen.md: RPDO1 (type 1) = controlword + target torque; TPDO1 (type 1) =
    /// position actual + velocity actual; TPDO2 = statusword alone, event-driven (255) with a
    /// 1 ms inhibit time; everything else disabled — also RPDO2/TPDO2's Elmo binary-interpreter
    /// default, which must not stay active during control.
    fn default() -> Self {
        let m = |e: &[MapEntry]| PdoMapping::new(e).unwrap_or(PdoMapping::EMPTY);
        let rpdo1 = PdoSpec {
            enabled: true,
            cob_id: None,
            transmission_type: 1,
            inhibit_100us: None,
            event_timer_ms: None,
            mapping: m(&[
                MapEntry::new(obj::CONTROLWORD, 0, 16),
                MapEntry::new(obj::TARGET_TORQUE, 0, 16),
            ]),
        };
        let tpdo1 = PdoSpec {
            enabled: true,
            cob_id: None,
            transmission_type: 1,
            inhibit_100us: None,
            event_timer_ms: None,
            mapping: m(&[
                MapEntry::new(obj::POSITION_ACTUAL, 0, 32),
                MapEntry::new(obj::VELOCITY_ACTUAL, 0, 32),
            ]),
        };
        let tpdo2 = PdoSpec {
            enabled: true,
            cob_id: None,
            transmission_type: 255,
            inhibit_100us: Some(10),
            event_timer_ms: None,
            mapping: m(&[MapEntry::new(obj::STATUSWORD, 0, 16)]),
        };
        PdoLayout {
            rpdo: [
                rpdo1,
                PdoSpec::DISABLED,
                PdoSpec::DISABLED,
                PdoSpec::DISABLED,
            ],
            tpdo: [tpdo1, tpdo2, PdoSpec::DISABLED, PdoSpec::DISABLED],
        }
    }
}

/// What "per mille" of target torque 0x6071 refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueBasis {
    /// ‰ of rated current 0x6075 [mA] (what Elmo Gold effectively does: 0x6075 = 0x6076 = 1000).
    RatedCurrent,
    /// ‰ of rated torque 0x6076 [mN·m] at the motor (CiA 402's definition).
    RatedTorque,
}

/// Conversion between joint units (rad, rad/s, N·m) and drive units (counts, counts/s, ‰).
///
/// Joint torque = gear × η × Kt × I (docs/canopen.md); joint angle = direction × counts × 2π /
/// counts_per_joint_rev + offset. The velocity methods here use the same count; a velocity
/// measured by another sensor (the bench: motor-side resolver through the gear) is scaled by
/// [`DriveConfig::velocity_counts_per_joint_rev`] / [`DriveConfig::velocity_rad_s`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scaling {
    /// Reducer ratio (Benrun BHS32-160: 160) [–], > 0.
    pub gear_ratio: f64,
    /// Reducer efficiency η, (0, 1].
    pub efficiency: f64,
    /// Motor torque constant Kt [N·m/A], > 0.
    pub kt_nm_per_a: f64,
    /// Rated current 0x6075 [mA], > 0.
    pub rated_current_ma: u32,
    /// Rated torque 0x6076 [mN·m], > 0.
    pub rated_torque_mnm: u32,
    /// Basis of the ‰ values.
    pub basis: TorqueBasis,
    /// Encoder counts per joint revolution (= motor counts/rev × gear when the encoder is on the
    /// motor) [count], > 0.
    pub counts_per_joint_rev: f64,
    /// +1 or −1: joint direction relative to the drive's positive direction.
    pub direction: f64,
    /// Joint angle at 0 counts [rad].
    pub offset_rad: f64,
    /// Torque command limit (also written to 0x6072) [‰], 1–32767.
    pub max_torque_permille: u16,
}

/// A torque command as sent, with diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct TorqueCommand {
    /// Target torque 0x6071 [‰].
    pub permille: i16,
    /// The request exceeded `max_torque_permille` and was clamped.
    pub saturated: bool,
    /// The request was NaN or infinite; 0 was sent instead.
    pub non_finite: bool,
}

impl Scaling {
    /// Joint torque [N·m] per 1 ‰ of target torque.
    pub fn nm_per_permille(&self) -> f64 {
        let motor_side = match self.basis {
            // 1 ‰ = rated_current/1000 mA = rated_current × 1e-6 A → × Kt N·m at the motor.
            TorqueBasis::RatedCurrent => f64::from(self.rated_current_ma) * 1e-6 * self.kt_nm_per_a,
            // 1 ‰ = rated_torque/1000 mN·m = rated_torque × 1e-6 N·m at the motor.
            TorqueBasis::RatedTorque => f64::from(self.rated_torque_mnm) * 1e-6,
        };
        motor_side * self.gear_ratio * self.efficiency * self.direction
    }

    /// Joint torque [N·m] → target torque [‰], clamped to ±max; non-finite → 0 (flagged).
    pub fn torque_command(&self, torque_nm: f64) -> TorqueCommand {
        if !torque_nm.is_finite() {
            return TorqueCommand {
                permille: 0,
                saturated: false,
                non_finite: true,
            };
        }
        let p = torque_nm / self.nm_per_permille();
        let max = f64::from(self.max_torque_permille.min(i16::MAX as u16));
        let saturated = p.abs() > max;
        let p = p.clamp(-max, max);
        TorqueCommand {
            permille: round_half_away(p) as i16,
            saturated,
            non_finite: false,
        }
    }

    /// Torque [‰] → joint torque [N·m].
    pub fn torque_nm(&self, permille: i16) -> f64 {
        f64::from(permille) * self.nm_per_permille()
    }

    /// Position actual [count] → joint angle [rad].
    pub fn position_rad(&self, counts: i32) -> f64 {
        self.direction * f64::from(counts) * core::f64::consts::TAU / self.counts_per_joint_rev
            + self.offset_rad
    }

    /// Velocity actual [count/s] → joint velocity [rad/s], with the position's counts per joint
    /// revolution (see [`DriveConfig::velocity_rad_s`] for a separate velocity sensor).
    pub fn velocity_rad_s(&self, counts_per_s: i32) -> f64 {
        self.direction * f64::from(counts_per_s) * core::f64::consts::TAU
            / self.counts_per_joint_rev
    }
}

/// `x.round()` (half away from zero) without std, exact for |x| < 2^52 (here |x| ≤ 32767):
/// the fraction `x − trunc(x)` is exact in binary floating point, so comparing it with ½
/// decides as std's `round` does, bit for bit.
fn round_half_away(x: f64) -> f64 {
    let t = x as i64 as f64;
    let frac = x - t;
    if frac >= 0.5 {
        t + 1.0
    } else if frac <= -0.5 {
        t - 1.0
    } else {
        t
    }
}

/// One drive (one joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveConfig {
    /// CANopen node id.
    pub node: NodeId,
    /// PDO layout.
    pub layout: PdoLayout,
    /// Unit conversion.
    pub scaling: Scaling,
    /// Counts per joint revolution of velocity actual 0x606C when it comes from another sensor
    /// than position actual 0x6064 (the bench: a 14-bit motor resolver through the 160:1 gear,
    /// 16384 × 160, against a 16-bit joint resolver, 65536) [count], finite and > 0; `None` =
    /// the position's, `scaling.counts_per_joint_rev`. Direction as `scaling.direction`.
    pub velocity_counts_per_joint_rev: Option<f64>,
    /// The drive's heartbeat producer time 0x1017 [ms].
    pub heartbeat_producer_ms: u16,
    /// How long the master waits for the drive's heartbeat before "lost drive heartbeat" [ms].
    pub heartbeat_consumer_ms: u16,
    /// The drive's consumer time for the master's heartbeat (0x1016 sub 1) [ms]; 0 = not checked.
    pub master_heartbeat_consumer_ms: u16,
    /// Abort connection option code 0x6007 (reaction to a lost heartbeat / bus-off).
    pub abort_connection_option: i16,
    /// Quick stop option code 0x605A.
    pub quick_stop_option: i16,
    /// Elmo 0x2F75 "extrapolation timeout cycles" written when `Some` (Gold only, check).
    pub extrapolation_cycles: Option<u16>,
    /// Check 0x6502 bit 9 (CST supported) during boot.
    pub check_supported_modes: bool,
}

/// A scaling value outside its range: the field, the value, its unit and the allowed range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalingError {
    /// The field (`velocity_counts_per_joint_rev`).
    pub field: &'static str,
    /// The value given.
    pub value: f64,
}

impl core::fmt::Display for ScalingError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{}: {} count/rev: allowed (0, {MAX_COUNTS_PER_REV}] count/rev",
            self.field, self.value
        )
    }
}

impl core::error::Error for ScalingError {}

/// Largest counts per revolution accepted (what an i32 position can count) [count].
pub const MAX_COUNTS_PER_REV: f64 = 2_147_483_647.0;

impl DriveConfig {
    /// The same drive with velocity actual 0x606C scaled by `counts` per joint revolution
    /// [count] (finite, in (0, [`MAX_COUNTS_PER_REV`]]) instead of the position's.
    pub fn with_velocity_counts_per_joint_rev(
        self,
        counts: f64,
    ) -> Result<DriveConfig, ScalingError> {
        if !(counts.is_finite() && counts > 0.0 && counts <= MAX_COUNTS_PER_REV) {
            return Err(ScalingError {
                field: "velocity_counts_per_joint_rev",
                value: counts,
            });
        }
        Ok(DriveConfig {
            velocity_counts_per_joint_rev: Some(counts),
            ..self
        })
    }

    /// Counts per joint revolution of velocity actual 0x606C in use [count]: the separate
    /// velocity sensor's, or the position's when none is configured.
    pub fn velocity_counts_per_rev(&self) -> f64 {
        self.velocity_counts_per_joint_rev
            .unwrap_or(self.scaling.counts_per_joint_rev)
    }

    /// Velocity actual [count/s] → joint velocity [rad/s]: direction × counts/s × 2π /
    /// [`DriveConfig::velocity_counts_per_rev`].
    pub fn velocity_rad_s(&self, counts_per_s: i32) -> f64 {
        self.scaling.direction * f64::from(counts_per_s) * core::f64::consts::TAU
            / self.velocity_counts_per_rev()
    }
}

/// The whole master.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterConfig {
    /// Drives; the first `n_drives` are used.
    pub drives: [Option<DriveConfig>; MAX_DRIVES],
    /// The master's own node id (its heartbeat is 0x700 + id; drives consume it via 0x1016).
    pub master_node: NodeId,
    /// The master's heartbeat producer time [ms]; 0 = none.
    pub master_heartbeat_ms: u16,
    /// SYNC period 0x1006 [µs].
    pub sync_period_us: u32,
    /// Consecutive missed cycles tolerated before "lost feedback" (N, docs/canopen.md; default 3).
    pub missed_cycle_tolerance: u16,
    /// Default SDO response timeout [µs].
    pub sdo_timeout_us: u64,
    /// How long the boot waits for every boot-up / NMT state / 402 state [µs].
    pub boot_timeout_us: u64,
    /// Reset sent at the start of the boot.
    pub reset: crate::nmt::NmtCommand,
}

impl MasterConfig {
    /// The configured drives, in order.
    pub fn drives(&self) -> impl Iterator<Item = &DriveConfig> {
        self.drives.iter().flatten()
    }

    /// Number of configured drives.
    pub fn n_drives(&self) -> usize {
        self.drives.iter().flatten().count()
    }
}

impl Scaling {
    /// The leg's joint defaults where docs/canopen.md fixes them (gear 160, Gold's 0x6075 = 0x6076 =
    /// 1000, ‰ relative to rated current) with the motor data given: Kt [N·m/A], encoder counts
    /// per motor revolution, efficiency.
    pub fn leg_joint(kt_nm_per_a: f64, counts_per_motor_rev: f64, efficiency: f64) -> Scaling {
        Scaling {
            gear_ratio: 160.0,
            efficiency,
            kt_nm_per_a,
            rated_current_ma: 1000,
            rated_torque_mnm: 1000,
            basis: TorqueBasis::RatedCurrent,
            counts_per_joint_rev: counts_per_motor_rev * 160.0,
            direction: 1.0,
            offset_rad: 0.0,
            max_torque_permille: 1000,
        }
    }
}

impl DriveConfig {
    /// A drive with the defaults of docs/canopen.md: default PDO layout, heartbeat 100 ms (consumed
    /// by the master with 300 ms), the master's heartbeat consumed by the drive with 300 ms,
    /// 0x6007 = 3 (quick stop on lost connection), 0x605A = 2 (quick stop ramp, then switch on
    /// disabled), no 0x2F75, CST support checked.
    pub fn new(node: NodeId, scaling: Scaling) -> DriveConfig {
        DriveConfig {
            node,
            layout: PdoLayout::default(),
            scaling,
            velocity_counts_per_joint_rev: None,
            heartbeat_producer_ms: 100,
            heartbeat_consumer_ms: 300,
            master_heartbeat_consumer_ms: 300,
            abort_connection_option: 3,
            quick_stop_option: 2,
            extrapolation_cycles: None,
            check_supported_modes: true,
        }
    }
}

impl MasterConfig {
    /// A master for these drives (at most [`MAX_DRIVES`]; extra ones are ignored) with the
    /// defaults: master node 127, heartbeat 100 ms, SYNC 1000 µs, N = 3, SDO timeout 100 ms,
    /// boot timeout 3 s, NMT reset node at boot.
    pub fn new(drives: &[DriveConfig]) -> MasterConfig {
        let mut d = [None; MAX_DRIVES];
        for (slot, c) in d.iter_mut().zip(drives) {
            *slot = Some(*c);
        }
        MasterConfig {
            drives: d,
            master_node: DEFAULT_MASTER_NODE,
            master_heartbeat_ms: 100,
            sync_period_us: 1000,
            missed_cycle_tolerance: 3,
            sdo_timeout_us: 100_000,
            boot_timeout_us: 3_000_000,
            reset: crate::nmt::NmtCommand::ResetNode,
        }
    }
}

/// The master's default node id, 127 (checked at compile time).
pub const DEFAULT_MASTER_NODE: NodeId = match NodeId::new(127) {
    Ok(n) => n,
    Err(_) => panic!("127 is a valid node id"),
};

#[cfg(test)]
mod tests {
    #[test]
    fn round_half_away_is_std_round() {
        // The target torque is `round(p) as i16`: the no_std rounding must give the same i16.
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            32766.5,
        ];
        xs.extend((0..20_000).map(|i| (i as f64 - 10_000.0) * 0.137 + 1e-9 * i as f64));
        for x in xs {
            assert_eq!(super::round_half_away(x), x.round(), "{x}");
        }
    }
}
