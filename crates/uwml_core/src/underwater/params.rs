//! The parameters of the underwater models and the run-time operating point.

use super::*;
use crate::error::{check_pos, check_range};
use crate::math;

/// The run-time operating point: ambient (≈ internal oil) pressure and oil temperature.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Environment {
    /// Ambient pressure \[MPa\] (joints are pressure-compensated, so internal ≈ ambient).
    /// 10.1 MPa ≈ 1000 m of seawater. Allowed [0, 120] (the deepest ocean is ≈ 110 MPa).
    pub pressure_mpa: f64,
    /// Compensation-oil temperature [°C]. Allowed [−5, 80].
    pub temperature_c: f64,
}

impl Environment {
    /// The project's operating point: 1000 m depth (10.1 MPa), 2 °C (docs/disturbances.md).
    pub const DEPTH_1000M: Environment = Environment {
        pressure_mpa: 10.1,
        temperature_c: 2.0,
    };

    /// Validate the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range(
            "env.pressure_mpa",
            "MPa",
            "[0, 120]",
            self.pressure_mpa,
            0.0,
            120.0,
        )?;
        check_range(
            "env.temperature_c",
            "°C",
            "[-5, 80]",
            self.temperature_c,
            -5.0,
            80.0,
        )
    }
}

impl Default for Environment {
    fn default() -> Self {
        Self::DEPTH_1000M
    }
}

/// Morison-model parameters of links 2 and 3 (link 1, with a1 = 0, has no hydrodynamic terms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydroParams {
    /// Seawater density ρw [kg/m³]; 1025 (seawater at 2 °C, surface salinity). Allowed [900, 1300].
    pub rho_w: f64,
    /// Gravitational acceleration g [m/s²] for buoyancy; 9.81. Allowed [9.7, 9.9].
    pub g: f64,
    /// Drag coefficient CD of a cylinder in cross-flow \[1\]; 1.2 (subcritical Reynolds number).
    /// Allowed [0, 5].
    pub cd: f64,
    /// Added-mass coefficient CA of a cylinder \[1\]; 1.0 (potential flow). Allowed [0, 3].
    pub ca: f64,
    /// Cylinder diameters (D2, D3) of links 2 and 3 \[m\]; (0.12, 0.08). Allowed (0, 0.5].
    pub diameter_m: [f64; 2],
    /// Cylinder lengths (a2, a3) of links 2 and 3 \[m\]; they must equal the leg's DH lengths
    /// (0.66, 0.85) of docs/conventions.md. Allowed (0, 3].
    pub length_m: [f64; 2],
}

impl HydroParams {
    /// The defaults of docs/disturbances.md.
    pub const DEFAULT: HydroParams = HydroParams {
        rho_w: 1025.0,
        g: 9.81,
        cd: 1.2,
        ca: 1.0,
        diameter_m: [0.12, 0.08],
        length_m: [0.66, 0.85],
    };

    /// Validate the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range(
            "hydro.rho_w",
            "kg/m^3",
            "[900, 1300]",
            self.rho_w,
            900.0,
            1300.0,
        )?;
        check_range("hydro.g", "m/s^2", "[9.7, 9.9]", self.g, 9.7, 9.9)?;
        check_range("hydro.cd", "1", "[0, 5]", self.cd, 0.0, 5.0)?;
        check_range("hydro.ca", "1", "[0, 3]", self.ca, 0.0, 3.0)?;
        check_pos(
            "hydro.diameter_m[0]",
            "m",
            "(0, 0.5]",
            self.diameter_m[0],
            0.5,
        )?;
        check_pos(
            "hydro.diameter_m[1]",
            "m",
            "(0, 0.5]",
            self.diameter_m[1],
            0.5,
        )?;
        check_pos("hydro.length_m[0]", "m", "(0, 3]", self.length_m[0], 3.0)?;
        check_pos("hydro.length_m[1]", "m", "(0, 3]", self.length_m[1], 3.0)
    }
}

impl Default for HydroParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Parameters of the dynamic seal resistance τf of one joint (rotary PTFE seal, O-ring energiser).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SealParams {
    /// Coulomb torque at zero pressure TC0 [N·m]; 2.0. Allowed [0, 100].
    pub tc0: f64,
    /// Pressure sensitivity of the Coulomb torque kp [N·m/MPa]; 0.3 (energiser squeeze grows
    /// with pressure). Allowed [0, 10].
    pub kp: f64,
    /// Breakaway (static) to Coulomb ratio rS = TS/TC \[1\]; 1.5. Allowed [1, 5].
    pub ts_ratio: f64,
    /// Stribeck velocity ωSt [rad/s]; 0.02. Allowed (0, 10].
    pub w_stribeck: f64,
    /// Smoothing velocity of the sign, ωε [rad/s]; 0.01 (tanh(q̇/ωε) replaces sign(q̇), so the
    /// model is continuous). Allowed (0, 1].
    pub w_eps: f64,
    /// Viscous coefficient at zero pressure bf0 [N·m·s/rad]; 1.0. Allowed [0, 1000].
    pub bf0: f64,
    /// Barus pressure–viscosity coefficient αp of the lubricating oil [1/MPa]; 0.017 (mineral
    /// oil). Allowed [0, 0.05].
    pub alpha_p: f64,
}

impl SealParams {
    /// The defaults of docs/disturbances.md (≈ 5 N·m Coulomb at 10 MPa).
    pub const DEFAULT: SealParams = SealParams {
        tc0: 2.0,
        kp: 0.3,
        ts_ratio: 1.5,
        w_stribeck: 0.02,
        w_eps: 0.01,
        bf0: 1.0,
        alpha_p: 0.017,
    };

    /// Validate the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("seal.tc0", "N*m", "[0, 100]", self.tc0, 0.0, 100.0)?;
        check_range("seal.kp", "N*m/MPa", "[0, 10]", self.kp, 0.0, 10.0)?;
        check_range("seal.ts_ratio", "1", "[1, 5]", self.ts_ratio, 1.0, 5.0)?;
        check_pos("seal.w_stribeck", "rad/s", "(0, 10]", self.w_stribeck, 10.0)?;
        check_pos("seal.w_eps", "rad/s", "(0, 1]", self.w_eps, 1.0)?;
        check_range("seal.bf0", "N*m*s/rad", "[0, 1000]", self.bf0, 0.0, 1000.0)?;
        check_range(
            "seal.alpha_p",
            "1/MPa",
            "[0, 0.05]",
            self.alpha_p,
            0.0,
            0.05,
        )
    }

    /// τf of one joint at velocity `dq` [rad/s] and pressure `p_mpa` \[MPa\] [N·m]
    /// (docs/disturbances.md "Dynamic seal resistance τf").
    #[inline]
    pub fn torque(&self, dq: f64, p_mpa: f64) -> f64 {
        self.torque_with(dq, p_mpa, math::exp(self.pressure_exponent(p_mpa)))
    }

    /// The Barus exponent αp p of bf(p) = bf0 exp(αp p) [1]: the models memoise its `exp`
    /// ([`ExpMemo`]) because it depends on the operating point only.
    #[inline]
    pub(crate) fn pressure_exponent(&self, p_mpa: f64) -> f64 {
        self.alpha_p * p_mpa
    }

    /// τf given `barus` = exp(αp p) [1]; the one body of [`SealParams::torque`], so the
    /// memoised and the direct evaluation are bit-identical.
    #[inline]
    pub(crate) fn torque_with(&self, dq: f64, p_mpa: f64, barus: f64) -> f64 {
        let tc = self.tc0 + self.kp * p_mpa;
        let ts = self.ts_ratio * tc;
        let r = dq / self.w_stribeck;
        let bf = self.bf0 * barus;
        (tc + (ts - tc) * math::exp(-r * r)) * math::tanh(dq / self.w_eps) + bf * dq
    }
}

impl Default for SealParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Parameters of the compensation-oil viscous resistance τs of one joint: rotor and wave
/// generator churning oil, reflected to the joint by the square of the gear ratio.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OilParams {
    /// Gear ratio N \[1\]; 160 (Benrun BHS32-160). Allowed [1, 1000].
    pub gear_ratio: f64,
    /// Geometric viscous coefficient cv \[m³\]; 1.8e-2 = 2 × 2π r³ ℓ / gap with r = 25 mm,
    /// ℓ = 46 mm, gap = 0.5 mm (Couette flow in the rotor and wave-generator gaps).
    /// Allowed [0, 1].
    pub cv: f64,
    /// Oil dynamic viscosity at atmospheric pressure and `t_ref_c`, μref [Pa·s]; 0.12 at 2 °C.
    /// Allowed (0, 10].
    pub mu_ref: f64,
    /// Reference temperature Tref of `mu_ref` [°C]; 2. Allowed [−5, 80].
    pub t_ref_c: f64,
    /// Viscosity–temperature coefficient bT of Reynolds' law μ ∝ exp(−bT T) [1/K]; 0.077
    /// (assumed: μ(20 °C) = μ(2 °C)/4, inside the 3–5× of docs/disturbances.md). Allowed [0, 0.2].
    pub b_temp: f64,
    /// Barus pressure–viscosity coefficient αp [1/MPa]; 0.017 (mineral oil). Allowed [0, 0.05].
    pub alpha_p: f64,
}

impl OilParams {
    /// The defaults of docs/disturbances.md (≈ 66 N·m·s/rad at 10 MPa and 2 °C).
    pub const DEFAULT: OilParams = OilParams {
        gear_ratio: 160.0,
        cv: 1.8e-2,
        mu_ref: 0.12,
        t_ref_c: 2.0,
        b_temp: 0.077,
        alpha_p: 0.017,
    };

    /// Validate the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range(
            "oil.gear_ratio",
            "1",
            "[1, 1000]",
            self.gear_ratio,
            1.0,
            1000.0,
        )?;
        check_range("oil.cv", "m^3", "[0, 1]", self.cv, 0.0, 1.0)?;
        check_pos("oil.mu_ref", "Pa*s", "(0, 10]", self.mu_ref, 10.0)?;
        check_range("oil.t_ref_c", "°C", "[-5, 80]", self.t_ref_c, -5.0, 80.0)?;
        check_range("oil.b_temp", "1/K", "[0, 0.2]", self.b_temp, 0.0, 0.2)?;
        check_range("oil.alpha_p", "1/MPa", "[0, 0.05]", self.alpha_p, 0.0, 0.05)
    }

    /// Oil viscosity μ(p, T) = μref exp(−bT (T − Tref)) exp(αp p) [Pa·s] at pressure `p_mpa`
    /// \[MPa\] and temperature `t_c` [°C] (docs/disturbances.md "Compensation-oil viscous resistance").
    #[inline]
    pub fn viscosity(&self, p_mpa: f64, t_c: f64) -> f64 {
        self.mu_ref * math::exp(self.exponent(p_mpa, t_c))
    }

    /// The exponent −bT (T − Tref) + αp p of μ(p, T) [1]: the models memoise its `exp`
    /// ([`ExpMemo`]) because it depends on the operating point only.
    #[inline]
    pub(crate) fn exponent(&self, p_mpa: f64, t_c: f64) -> f64 {
        -self.b_temp * (t_c - self.t_ref_c) + self.alpha_p * p_mpa
    }

    /// Joint-side viscous coefficient N² cv μ(p, T) [N·m·s/rad].
    #[inline]
    pub fn coefficient(&self, p_mpa: f64, t_c: f64) -> f64 {
        self.coefficient_with(math::exp(self.exponent(p_mpa, t_c)))
    }

    /// N² cv μ given `e` = exp(exponent) [1]; the one body of [`OilParams::coefficient`], so
    /// the memoised and the direct evaluation are bit-identical.
    #[inline]
    pub(crate) fn coefficient_with(&self, e: f64) -> f64 {
        self.gear_ratio * self.gear_ratio * self.cv * (self.mu_ref * e)
    }

    /// τs of one joint at velocity `dq` [rad/s] [N·m].
    #[inline]
    pub fn torque(&self, dq: f64, p_mpa: f64, t_c: f64) -> f64 {
        self.coefficient(p_mpa, t_c) * dq
    }
}

impl Default for OilParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Largest number of speed breakpoints of a [`SpeedPressureTable`].
pub const TABLE_MAX_SPEEDS: usize = 25;
/// Largest number of pressure breakpoints of a [`SpeedPressureTable`].
pub const TABLE_MAX_PRESSURES: usize = 6;

/// A joint torque tabulated over joint speed × pressure, as the paper's bench data (Figs. 3–4).
///
/// Fixed capacity (no allocation): up to [`TABLE_MAX_SPEEDS`] × [`TABLE_MAX_PRESSURES`]
/// breakpoints. Evaluation is bilinear; outside the speed range it extrapolates linearly from the
/// end segment (viscous torque keeps growing with speed), outside the pressure range it holds the
/// nearest pressure row (no extrapolation beyond tested depths). Tables do not depend on
/// temperature: they describe the bench's oil temperature.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedPressureTable {
    n_speed: usize,
    n_pressure: usize,
    speed: [f64; TABLE_MAX_SPEEDS],
    pressure: [f64; TABLE_MAX_PRESSURES],
    torque: [[f64; TABLE_MAX_SPEEDS]; TABLE_MAX_PRESSURES],
}

impl SpeedPressureTable {
    /// Build a table from speed breakpoints [rad/s] (strictly increasing, 2…25), pressure
    /// breakpoints \[MPa\] (strictly increasing, 1…6) and torques [N·m], `torque[i_p][i_v]`,
    /// given row by row in `torque_rows` (length `pressure.len() × speed.len()`).
    pub fn new(speed: &[f64], pressure: &[f64], torque_rows: &[f64]) -> Result<Self, ParamError> {
        let err = ParamError::new;
        if speed.len() < 2 || speed.len() > TABLE_MAX_SPEEDS {
            return Err(err(
                "table.speed (count)",
                "1",
                "[2, 25]",
                speed.len() as f64,
            ));
        }
        if pressure.is_empty() || pressure.len() > TABLE_MAX_PRESSURES {
            return Err(err(
                "table.pressure (count)",
                "1",
                "[1, 6]",
                pressure.len() as f64,
            ));
        }
        if torque_rows.len() != speed.len() * pressure.len() {
            return Err(err(
                "table.torque (count)",
                "1",
                "= len(speed) * len(pressure)",
                torque_rows.len() as f64,
            ));
        }
        let mut t = SpeedPressureTable {
            n_speed: speed.len(),
            n_pressure: pressure.len(),
            speed: [0.0; TABLE_MAX_SPEEDS],
            pressure: [0.0; TABLE_MAX_PRESSURES],
            torque: [[0.0; TABLE_MAX_SPEEDS]; TABLE_MAX_PRESSURES],
        };
        for (i, &v) in speed.iter().enumerate() {
            check_range("table.speed", "rad/s", "finite, |v| <= 1000", v, -1e3, 1e3)?;
            if i > 0 && v <= speed[i - 1] {
                return Err(err("table.speed", "rad/s", "strictly increasing", v));
            }
            t.speed[i] = v;
        }
        for (i, &p) in pressure.iter().enumerate() {
            check_range("table.pressure", "MPa", "[0, 120]", p, 0.0, 120.0)?;
            if i > 0 && p <= pressure[i - 1] {
                return Err(err("table.pressure", "MPa", "strictly increasing", p));
            }
            t.pressure[i] = p;
        }
        for (k, &tau) in torque_rows.iter().enumerate() {
            check_range("table.torque", "N*m", "finite, |τ| <= 1e5", tau, -1e5, 1e5)?;
            t.torque[k / speed.len()][k % speed.len()] = tau;
        }
        Ok(t)
    }

    /// Sample a parametric seal model onto a table (the grid of a bench test).
    pub fn from_seal(
        seal: &SealParams,
        speed: &[f64],
        pressure: &[f64],
    ) -> Result<Self, ParamError> {
        Self::sample(speed, pressure, |v, p| seal.torque(v, p))
    }

    /// Sample a parametric oil model at temperature `t_c` [°C] onto a table.
    pub fn from_oil(
        oil: &OilParams,
        t_c: f64,
        speed: &[f64],
        pressure: &[f64],
    ) -> Result<Self, ParamError> {
        Self::sample(speed, pressure, |v, p| oil.torque(v, p, t_c))
    }

    fn sample(
        speed: &[f64],
        pressure: &[f64],
        f: impl Fn(f64, f64) -> f64,
    ) -> Result<Self, ParamError> {
        let (ns, np) = (speed.len(), pressure.len());
        if !(2..=TABLE_MAX_SPEEDS).contains(&ns) || !(1..=TABLE_MAX_PRESSURES).contains(&np) {
            // Let `new` report the bad count.
            return Self::new(speed, pressure, &[]);
        }
        let mut rows = [0.0; TABLE_MAX_SPEEDS * TABLE_MAX_PRESSURES];
        for (ip, &p) in pressure.iter().enumerate() {
            for (iv, &v) in speed.iter().enumerate() {
                rows[ip * ns + iv] = f(v, p);
            }
        }
        Self::new(speed, pressure, &rows[..ns * np])
    }

    /// Speed breakpoints [rad/s].
    pub fn speeds(&self) -> &[f64] {
        &self.speed[..self.n_speed]
    }
    /// Pressure breakpoints \[MPa\].
    pub fn pressures(&self) -> &[f64] {
        &self.pressure[..self.n_pressure]
    }

    /// Linear interpolation along speed in pressure row `ip`, extrapolating from the end segments.
    #[inline]
    fn row(&self, ip: usize, v: f64) -> f64 {
        let n = self.n_speed;
        // Segment index: the last i with speed[i] ≤ v, clamped to [0, n−2].
        let mut i = 0;
        while i + 2 < n && self.speed[i + 1] <= v {
            i += 1;
        }
        let (v0, v1) = (self.speed[i], self.speed[i + 1]);
        let (t0, t1) = (self.torque[ip][i], self.torque[ip][i + 1]);
        t0 + (t1 - t0) * (v - v0) / (v1 - v0)
    }

    /// The tabulated torque at speed `dq` [rad/s] and pressure `p_mpa` \[MPa\] [N·m].
    pub fn eval(&self, dq: f64, p_mpa: f64) -> f64 {
        // Speeds beyond ±1000 rad/s are not physical for this leg; clamping keeps the
        // extrapolation finite for any finite input.
        let v = dq.clamp(-1e3, 1e3);
        let np = self.n_pressure;
        if np == 1 || p_mpa <= self.pressure[0] {
            return self.row(0, v);
        }
        if p_mpa >= self.pressure[np - 1] {
            return self.row(np - 1, v);
        }
        let mut j = 0;
        while j + 2 < np && self.pressure[j + 1] <= p_mpa {
            j += 1;
        }
        let w = (p_mpa - self.pressure[j]) / (self.pressure[j + 1] - self.pressure[j]);
        (1.0 - w) * self.row(j, v) + w * self.row(j + 1, v)
    }
}

/// The seal-resistance model of one joint: parametric or a bench table.
// The table variant is ~1.2 kB by design: fixed capacity instead of a heap allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SealModel {
    /// The parametric Stribeck–Coulomb–viscous model.
    Parametric(SealParams),
    /// A speed × pressure table.
    Table(SpeedPressureTable),
}

impl SealModel {
    /// τf [N·m] at joint speed `dq` [rad/s] in environment `env`.
    #[inline]
    pub fn torque(&self, dq: f64, env: &Environment) -> f64 {
        match self {
            SealModel::Parametric(p) => p.torque(dq, env.pressure_mpa),
            SealModel::Table(t) => t.eval(dq, env.pressure_mpa),
        }
    }
    /// Validate the parametric variant (a table is validated when built).
    pub fn validate(&self) -> Result<(), ParamError> {
        match self {
            SealModel::Parametric(p) => p.validate(),
            SealModel::Table(_) => Ok(()),
        }
    }
}

/// The compensation-oil model of one joint: parametric or a bench table.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OilModel {
    /// The parametric viscous model with pressure and temperature dependence.
    Parametric(OilParams),
    /// A speed × pressure table (at the bench's oil temperature; temperature is ignored).
    Table(SpeedPressureTable),
}

impl OilModel {
    /// τs [N·m] at joint speed `dq` [rad/s] in environment `env`.
    #[inline]
    pub fn torque(&self, dq: f64, env: &Environment) -> f64 {
        match self {
            OilModel::Parametric(p) => p.torque(dq, env.pressure_mpa, env.temperature_c),
            OilModel::Table(t) => t.eval(dq, env.pressure_mpa),
        }
    }
    /// Validate the parametric variant (a table is validated when built).
    pub fn validate(&self) -> Result<(), ParamError> {
        match self {
            OilModel::Parametric(p) => p.validate(),
            OilModel::Table(_) => Ok(()),
        }
    }
}

/// Which underwater terms a model includes (each can be switched off, e.g. for an ablation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Terms {
    /// Morison drag (part of τw).
    pub drag: bool,
    /// Buoyancy (part of τw).
    pub buoyancy: bool,
    /// Added mass MA(q) in the inertia matrix.
    pub added_mass: bool,
    /// Seal resistance τf.
    pub seal: bool,
    /// Compensation-oil resistance τs.
    pub oil: bool,
}

impl Terms {
    /// Every term on.
    pub const ALL: Terms = Terms {
        drag: true,
        buoyancy: true,
        added_mass: true,
        seal: true,
        oil: true,
    };
    /// Every term off (the model reduces to its rigid-body part).
    pub const NONE: Terms = Terms {
        drag: false,
        buoyancy: false,
        added_mass: false,
        seal: false,
        oil: false,
    };
    /// True when the hydrodynamic quadrature is needed.
    #[inline]
    pub fn any_hydro(&self) -> bool {
        self.drag || self.buoyancy || self.added_mass
    }
}

/// All underwater model parameters (true values by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnderwaterParams {
    /// Morison drag, added mass and buoyancy of links 2–3.
    pub hydro: HydroParams,
    /// Seal model per joint.
    pub seal: [SealModel; 3],
    /// Compensation-oil model per joint.
    pub oil: [OilModel; 3],
}

impl UnderwaterParams {
    /// The true models of docs/disturbances.md (same seal and oil parameters on every joint).
    pub const DEFAULT: UnderwaterParams = UnderwaterParams {
        hydro: HydroParams::DEFAULT,
        seal: [SealModel::Parametric(SealParams::DEFAULT); 3],
        oil: [OilModel::Parametric(OilParams::DEFAULT); 3],
    };

    /// Validate every parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.hydro.validate()?;
        for s in &self.seal {
            s.validate()?;
        }
        for o in &self.oil {
            o.validate()?;
        }
        Ok(())
    }
}

impl Default for UnderwaterParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}
