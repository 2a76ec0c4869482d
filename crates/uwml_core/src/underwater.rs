//! Underwater disturbance models: hydrodynamics τw, dynamic seal resistance τf and
//! compensation-oil viscous resistance τs of eq. (3), `τ = M q̈ + C q̇ + G + τf + τs − τw + d`,
//! with the nominal/true split of eq. (4).
//!
//! The paper takes τf and τs from bench tables (its Figs. 3–4) and τw from fitted hydrodynamic
//! parameters of another article; neither is available, so the defaults here are the project's
//! (`DISTURBANCES.md`, documented in `docs/disturbances.md`): physically grounded forms with
//! literature-anchored but assumed numbers. Every number is a parameter; τf and τs can be
//! replaced by a lookup table over speed × pressure ([`SpeedPressureTable`]) as the paper did.
//!
//! - **Hydrodynamics** (Morison strip model): links 2 and 3 are cylinders spanning
//!   `x ∈ [−aᵢ, 0]` of DH frame {i}. At a point r with `v = Jv(r) q̇`, the normal velocity
//!   `vn = (I − eeᵀ) v` (e = link axis) gives drag `dF = −½ ρw CD D |vn| vn dr`; the normal
//!   acceleration `(I − eeᵀ) Jv q̈` gives the added-mass force `dF = −ρw CA (πD²/4) an dr`,
//!   i.e. an added-mass matrix `MA(q) = Σ ρw CA A ∫ Jvᵀ (I − eeᵀ) Jv dr`; buoyancy is
//!   `dF = +ρw g A ẑ dr`. `τw = Σ ∫ Jvᵀ dF`. The added-mass force uses `Jv q̈` only (the
//!   convective `J̇v q̇` part is omitted): the standard simplification, which makes MA a plain
//!   inertia addition but is not energy-consistent (MA(q) changes along the motion without the
//!   matching Coriolis terms). Integrals use 8-point Gauss–Legendre quadrature per link by
//!   default ([`Quadrature::GaussLegendre8`], exact for buoyancy and MA, which are polynomial in
//!   r) or midpoint strips ([`Quadrature::Strips`]) for the convergence check. [`hydro_terms`]
//!   evaluates them in the plane of links 2–3, where the projected point Jacobian is affine
//!   along each link: buoyancy, MA and link 2's drag in closed form (what GL8 sums to, exactly),
//!   link 3's drag at the 8 nodes — the rule's own sum, rearranged, not an approximation.
//! - The operating-point factors exp(αp p) of τf and μ(p, T) of τs are evaluated when the
//!   environment is set ([`UnderwaterNominal::set_environment`]), not in every step.
//! - **Seal** (rotary PTFE seal with O-ring energiser):
//!   `τf = [TC(p) + (TS(p) − TC(p)) exp(−(q̇/ωSt)²)] tanh(q̇/ωε) + bf(p) q̇`,
//!   `TC = TC0 + kp p`, `TS = rS TC`, `bf = bf0 exp(αp p)`.
//! - **Compensation oil**: `τs = N² cv μ(p, T) q̇`, `μ = μref exp(−bT (T − Tref)) exp(αp p)`.
//!
//! Pressure p [MPa] and oil temperature T [°C] are run-time inputs ([`Environment`]), held in the
//! model and changeable between steps ([`UnderwaterNominal::set_environment`]).
//!
//! Everything is `Copy`, `no_std`, allocation-free; evaluation never fails once the parameters
//! have been validated (`validate()` names the field, its unit and the allowed range).

use crate::dynamics::{NominalDynamics, PlantDynamics};
use crate::math::{self, Mat3, Vec3, ZERO3};

/// The core's parameter error, defined in [`crate::error`] (the interval is its `allowed`).
pub use crate::error::ParamError;

/// Check `lo ≤ value ≤ hi` (finite); the error names the field, unit and range.
pub(crate) fn check_range(
    field: &'static str,
    unit: &'static str,
    range: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
) -> Result<(), ParamError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ParamError::new(field, unit, range, value))
    }
}

/// Check `lo < value ≤ hi` (finite); for quantities that must be strictly positive.
pub(crate) fn check_pos(
    field: &'static str,
    unit: &'static str,
    range: &'static str,
    value: f64,
    hi: f64,
) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 && value <= hi {
        Ok(())
    } else {
        Err(ParamError::new(field, unit, range, value))
    }
}

/// The run-time operating point: ambient (≈ internal oil) pressure and oil temperature.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Environment {
    /// Ambient pressure [MPa] (joints are pressure-compensated, so internal ≈ ambient).
    /// 10.1 MPa ≈ 1000 m of seawater. Allowed [0, 120] (the deepest ocean is ≈ 110 MPa).
    pub pressure_mpa: f64,
    /// Compensation-oil temperature [°C]. Allowed [−5, 80].
    pub temperature_c: f64,
}

impl Environment {
    /// The project's operating point: 1000 m depth (10.1 MPa), 2 °C (DISTURBANCES.md).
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
    /// Drag coefficient CD of a cylinder in cross-flow [1]; 1.2 (subcritical Reynolds number).
    /// Allowed [0, 5].
    pub cd: f64,
    /// Added-mass coefficient CA of a cylinder [1]; 1.0 (potential flow). Allowed [0, 3].
    pub ca: f64,
    /// Cylinder diameters (D2, D3) of links 2 and 3 [m]; (0.12, 0.08). Allowed (0, 0.5].
    pub diameter_m: [f64; 2],
    /// Cylinder lengths (a2, a3) of links 2 and 3 [m]; they must equal the leg's DH lengths
    /// (0.66, 0.85) of SPEC §1. Allowed (0, 3].
    pub length_m: [f64; 2],
}

impl HydroParams {
    /// The defaults of DISTURBANCES.md.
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
    /// Breakaway (static) to Coulomb ratio rS = TS/TC [1]; 1.5. Allowed [1, 5].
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
    /// The defaults of DISTURBANCES.md (≈ 5 N·m Coulomb at 10 MPa).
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

    /// τf of one joint at velocity `dq` [rad/s] and pressure `p_mpa` [MPa] [N·m]
    /// (DISTURBANCES.md "Dynamic seal resistance τf").
    #[inline]
    pub fn torque(&self, dq: f64, p_mpa: f64) -> f64 {
        self.torque_with(dq, p_mpa, math::exp(self.pressure_exponent(p_mpa)))
    }

    /// The Barus exponent αp p of bf(p) = bf0 exp(αp p) [1]: the models memoise its `exp`
    /// ([`ExpMemo`]) because it depends on the operating point only.
    #[inline]
    fn pressure_exponent(&self, p_mpa: f64) -> f64 {
        self.alpha_p * p_mpa
    }

    /// τf given `barus` = exp(αp p) [1]; the one body of [`SealParams::torque`], so the
    /// memoised and the direct evaluation are bit-identical.
    #[inline]
    fn torque_with(&self, dq: f64, p_mpa: f64, barus: f64) -> f64 {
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
    /// Gear ratio N [1]; 160 (Benrun BHS32-160). Allowed [1, 1000].
    pub gear_ratio: f64,
    /// Geometric viscous coefficient cv [m³]; 1.8e-2 = 2 × 2π r³ ℓ / gap with r = 25 mm,
    /// ℓ = 46 mm, gap = 0.5 mm (Couette flow in the rotor and wave-generator gaps).
    /// Allowed [0, 1].
    pub cv: f64,
    /// Oil dynamic viscosity at atmospheric pressure and `t_ref_c`, μref [Pa·s]; 0.12 at 2 °C.
    /// Allowed (0, 10].
    pub mu_ref: f64,
    /// Reference temperature Tref of `mu_ref` [°C]; 2. Allowed [−5, 80].
    pub t_ref_c: f64,
    /// Viscosity–temperature coefficient bT of Reynolds' law μ ∝ exp(−bT T) [1/K]; 0.077
    /// (assumed: μ(20 °C) = μ(2 °C)/4, inside the 3–5× of DISTURBANCES.md). Allowed [0, 0.2].
    pub b_temp: f64,
    /// Barus pressure–viscosity coefficient αp [1/MPa]; 0.017 (mineral oil). Allowed [0, 0.05].
    pub alpha_p: f64,
}

impl OilParams {
    /// The defaults of DISTURBANCES.md (≈ 66 N·m·s/rad at 10 MPa and 2 °C).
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
    /// [MPa] and temperature `t_c` [°C] (DISTURBANCES.md "Compensation-oil viscous resistance").
    #[inline]
    pub fn viscosity(&self, p_mpa: f64, t_c: f64) -> f64 {
        self.mu_ref * math::exp(self.exponent(p_mpa, t_c))
    }

    /// The exponent −bT (T − Tref) + αp p of μ(p, T) [1]: the models memoise its `exp`
    /// ([`ExpMemo`]) because it depends on the operating point only.
    #[inline]
    fn exponent(&self, p_mpa: f64, t_c: f64) -> f64 {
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
    fn coefficient_with(&self, e: f64) -> f64 {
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
    /// breakpoints [MPa] (strictly increasing, 1…6) and torques [N·m], `torque[i_p][i_v]`,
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
    /// Pressure breakpoints [MPa].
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

    /// The tabulated torque at speed `dq` [rad/s] and pressure `p_mpa` [MPa] [N·m].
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
    fn any_hydro(&self) -> bool {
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
    /// The true models of DISTURBANCES.md (same seal and oil parameters on every joint).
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

/// The quadrature used along each link for the Morison integrals.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quadrature {
    /// 8-point Gauss–Legendre per link (default): exact for buoyancy and MA (polynomial of degree
    /// ≤ 2 in r) and for link 2's drag (∝ r³), within 1 % of fine strips for link 3's drag.
    GaussLegendre8,
    /// `n` equal midpoint strips per link (`n ≥ 1`; 0 is treated as 1), for convergence checks.
    Strips(u16),
}

/// Nodes of the 8-point Gauss–Legendre rule on [−1, 1] (Abramowitz & Stegun, Table 25.4;
/// the published digits are kept).
#[allow(clippy::excessive_precision)]
const GL8_X: [f64; 8] = [
    -0.960_289_856_497_536_3,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329_0,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329_0,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
/// Weights of the 8-point Gauss–Legendre rule (sum 2).
#[allow(clippy::excessive_precision)]
const GL8_W: [f64; 8] = [
    0.101_228_536_290_376_3,
    0.222_381_034_453_374_5,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362_0,
    0.362_683_783_378_362_0,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// The hydrodynamic generalised forces on the leg at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydroTerms {
    /// Drag part of τw [N·m] (opposes motion).
    pub drag: Vec3,
    /// Buoyancy part of τw [N·m].
    pub buoyancy: Vec3,
    /// Added-mass matrix MA(q) [kg·m²], symmetric positive semi-definite; the added-mass part of
    /// τw is `−MA q̈`.
    pub added_mass: Mat3,
}

/// The DH frames {0}…{3} of the leg (SPEC §1): rotation `R_0i` and origin `o_i` [m].
///
/// Computed here from the standard distal DH table (θ1 = q1 + π/2, θ2 = q2, θ3 = q3 − π/2,
/// a = (0, a2, a3), α = (π/2, 0, 0)) so that the hydrodynamics only needs the link lengths; a
/// test checks it against the leg model's kinematics.
pub fn link_frames(q: &Vec3, a2: f64, a3: f64) -> [(Mat3, Vec3); 4] {
    let theta = [
        q[0] + core::f64::consts::FRAC_PI_2,
        q[1],
        q[2] - core::f64::consts::FRAC_PI_2,
    ];
    let a = [0.0, a2, a3];
    // (sin α, cos α) for α = (π/2, 0, 0), exact.
    let sa = [1.0, 0.0, 0.0];
    let ca = [0.0, 1.0, 1.0];
    let mut frames = [(crate::math::IDENTITY3, ZERO3); 4];
    for i in 0..3 {
        let (st, ct) = math::sin_cos(theta[i]);
        // A_i = Rz(θ) Tx(a) Rx(α).
        let rot: Mat3 = [
            [ct, -st * ca[i], st * sa[i]],
            [st, ct * ca[i], -ct * sa[i]],
            [0.0, sa[i], ca[i]],
        ];
        let d: Vec3 = [a[i] * ct, a[i] * st, 0.0];
        let (r_prev, o_prev) = frames[i];
        let r = math::mat_mul(&r_prev, &rot);
        let o = math::add(&o_prev, &math::mat_vec(&r_prev, &d));
        frames[i + 1] = (r, o);
    }
    frames
}

/// Position and linear-velocity Jacobian of the point at `x` [m] along the x-axis of frame {link}
/// (`link` ∈ 1..=3), from precomputed `frames`: `Jv[:, j] = z_{j−1} × (p − o_{j−1})` for j ≤ link.
#[inline]
pub fn point_on_link(frames: &[(Mat3, Vec3); 4], link: usize, x: f64) -> (Vec3, Mat3) {
    let (r, o) = frames[link];
    let p = [o[0] + x * r[0][0], o[1] + x * r[1][0], o[2] + x * r[2][0]];
    let mut jv = [[0.0; 3]; 3];
    for j in 0..link {
        let (rj, oj) = frames[j];
        let z = [rj[0][2], rj[1][2], rj[2][2]];
        let c = math::cross(&z, &math::sub(&p, &oj));
        jv[0][j] = c[0];
        jv[1][j] = c[1];
        jv[2][j] = c[2];
    }
    (p, jv)
}

/// One link's Morison integrands in the plane of links 2–3, as affine functions of the
/// distance ξ ∈ [0, a] from the link's proximal joint (see [`hydro_terms`]).
#[derive(Clone, Copy)]
struct PlanarLink {
    /// Length a [m].
    len: f64,
    /// Horizontal distance of the point from the joint-1 axis, `px = px0 + px1 ξ` [m].
    px0: f64,
    px1: f64,
    /// Joint-2 lever `g1 = e·p = g10 + ξ` [m] (the joint-3 lever is `g2 = ξ` on link 3, 0 on link 2).
    g10: f64,
    /// 1 on link 3 (joint 3 moves it), 0 on link 2.
    has_joint3: f64,
    /// ρw g A [N/m], ρw CA A [kg/m], −½ ρw CD D [kg/m²] of the link's cylinder.
    buoy_k: f64,
    am_k: f64,
    drag_k: f64,
}

impl PlanarLink {
    /// Drag sums `Σ w ‖vn‖ (px² q̇1, g1 u, g2 u)` over the nodes `(ξ, w)` (without `drag_k`).
    #[inline]
    fn drag_sums(&self, dq: &Vec3, nodes: impl Iterator<Item = (f64, f64)>) -> Vec3 {
        let mut t = ZERO3;
        for (xi, w) in nodes {
            let px = self.px0 + self.px1 * xi;
            let g1 = self.g10 + xi;
            let g2 = self.has_joint3 * xi;
            // In-plane normal speed u and out-of-plane speed px q̇1 (the normal velocity's two
            // components in the basis (ẑ1 × e, ẑ1)).
            let u = g1 * dq[1] + g2 * dq[2];
            let wz = px * dq[0];
            let c = w * math::sqrt(u * u + wz * wz);
            t[0] += c * px * wz;
            t[1] += c * g1 * u;
            t[2] += c * g2 * u;
        }
        t
    }
}

/// `∫₀ᵃ (α + βξ)(γ + δξ) dξ` from the moments a, a²/2, a³/3.
#[inline]
fn int_lin2(m: &[f64; 3], alpha: f64, beta: f64, gamma: f64, delta: f64) -> f64 {
    alpha * gamma * m[0] + (alpha * delta + beta * gamma) * m[1] + beta * delta * m[2]
}

/// Evaluate the Morison integrals (drag, buoyancy, added-mass matrix) at `(q, dq)`
/// (DISTURBANCES.md "Hydrodynamics τw"; τw enters eq. (3) as −τw). Units: `q` [rad], `dq`
/// [rad/s]; drag and buoyancy [N·m], added mass [kg·m²].
///
/// The per-node sum of the chosen rule, rearranged (see `docs/disturbances.md`): in frame {1}
/// links 2–3 lie in the x₁y₁ plane, joints 2–3 turn about ẑ₁ and joint 1 about ŷ₁ (the vertical,
/// which is also the buoyancy direction). At the point p = o + ξ e of a link (ξ from its proximal
/// joint, e its axis) the point-Jacobian columns projected normal to e are `−px ẑ₁` (joint 1),
/// `g1 ẑ₁ × e` (joint 2, `g1 = e·p`) and `g2 ẑ₁ × e` (joint 3, `g2 = ξ` on link 3), where
/// `px`, `g1`, `g2` are affine in ξ. Hence:
/// - buoyancy `τj = ρw g A ∫ (p − o_{j−1})ₓ dξ` and added mass
///   `MA = ρw CA A ∫ diag-block(px², [g1², g1 g2; g1 g2, g2²]) dξ` are integrals of polynomials
///   of degree ≤ 2 — closed form, and the 8-point Gauss–Legendre sum equals them exactly
///   (rounding aside); MA couples joint 1 to neither joint 2 nor 3;
/// - drag `τ = −½ ρw CD D Σ w ‖vn‖ (px² q̇1, g1 u, g2 u)` with `u = g1 q̇2 + g2 q̇3` and
///   `‖vn‖ = √(u² + (px q̇1)²)`: on link 2 every factor is ∝ ξ, so its integrand is
///   `ξ³ × const` (closed form, exact for GL8); link 3 keeps the 8 nodes.
///
/// `Quadrature::Strips(n)` evaluates every term at its n midpoints the same way. The tests check
/// both rules against the plain per-node 3-D evaluation (`link_frames`, `point_on_link`) to
/// 1e-12 relative. Only the terms selected in `terms` are computed (the others are zero).
/// Independent of q1 (a rotation about the vertical). Allocation-free; finite for finite inputs.
pub fn hydro_terms(
    hp: &HydroParams,
    q: &Vec3,
    dq: &Vec3,
    quad: Quadrature,
    terms: Terms,
) -> HydroTerms {
    let mut out = HydroTerms {
        drag: ZERO3,
        buoyancy: ZERO3,
        added_mass: [[0.0; 3]; 3],
    };
    if !terms.any_hydro() {
        return out;
    }
    let (s2, c2) = math::sin_cos(q[1]);
    let (s3, c3) = math::sin_cos(q[2]);
    // θ2 = q2, θ3 = q3 − π/2 (SPEC §1): e2 = (cos q2, sin q2), e3 = (sin(q2+q3), −cos(q2+q3))
    // in frame {1}, and e3·e2 = sin q3.
    let s23 = s2 * c3 + c2 * s3;
    let (a2, a3) = (hp.length_m[0], hp.length_m[1]);
    let link = |l: usize| {
        let dia = hp.diameter_m[l];
        let area = core::f64::consts::PI * dia * dia / 4.0;
        let (len, px0, px1, g10, has_joint3) = if l == 0 {
            (a2, 0.0, c2, 0.0, 0.0)
        } else {
            (a3, a2 * c2, s23, a2 * s3, 1.0)
        };
        PlanarLink {
            len,
            px0,
            px1,
            g10,
            has_joint3,
            buoy_k: hp.rho_w * hp.g * area,
            am_k: hp.rho_w * hp.ca * area,
            drag_k: -0.5 * hp.rho_w * hp.cd * dia,
        }
    };
    let links = [link(0), link(1)];
    match quad {
        Quadrature::GaussLegendre8 => {
            let [l2, l3] = &links;
            // ∫₀ᵃ ξᵏ dξ, k = 0, 1, 2, of each link.
            let m2 = [a2, a2 * a2 / 2.0, a2 * a2 * a2 / 3.0];
            let m3 = [a3, a3 * a3 / 2.0, a3 * a3 * a3 / 3.0];
            if terms.buoyancy {
                // τ2 = F ∫ px over both links; τ3 = F ∫ (p − o2)ₓ = F s23 ∫ ξ over link 3.
                out.buoyancy[1] =
                    l2.buoy_k * (l2.px1 * m2[1]) + l3.buoy_k * (l3.px0 * m3[0] + l3.px1 * m3[1]);
                out.buoyancy[2] = l3.buoy_k * (l3.px1 * m3[1]);
            }
            if terms.added_mass {
                // Link 2: px = c2 ξ, g1 = ξ; link 3: px, g1 = g10 + ξ, g2 = ξ.
                let ma = &mut out.added_mass;
                ma[0][0] = l2.am_k * (l2.px1 * l2.px1 * m2[2])
                    + l3.am_k * int_lin2(&m3, l3.px0, l3.px1, l3.px0, l3.px1);
                ma[1][1] = l2.am_k * m2[2] + l3.am_k * int_lin2(&m3, l3.g10, 1.0, l3.g10, 1.0);
                ma[1][2] = l3.am_k * (l3.g10 * m3[1] + m3[2]);
                ma[2][1] = ma[1][2];
                ma[2][2] = l3.am_k * m3[2];
            }
            if terms.drag {
                // Link 2: px = c2 ξ, g1 = ξ, u = ξ q̇2, so ‖vn‖ = ξ V and the integrand is
                // ξ³ × const: ∫ = a⁴/4 (GL8 is exact for it).
                let v = math::sqrt(dq[1] * dq[1] + (c2 * dq[0]) * (c2 * dq[0]));
                let i3 = l2.drag_k * v * (a2 * a2) * (a2 * a2) / 4.0;
                // Link 3: the 8 nodes.
                let half = 0.5 * a3;
                let nodes = (0..8).map(|i| (half + half * GL8_X[i], half * GL8_W[i]));
                let t3 = l3.drag_sums(dq, nodes);
                out.drag = [
                    i3 * (c2 * c2) * dq[0] + l3.drag_k * t3[0],
                    i3 * dq[1] + l3.drag_k * t3[1],
                    l3.drag_k * t3[2],
                ];
            }
        }
        Quadrature::Strips(n) => {
            let n = n.max(1);
            for k in &links {
                let h = k.len / n as f64;
                let nodes = (0..n).map(|i| ((i as f64 + 0.5) * h, h));
                let j3 = k.has_joint3;
                for (xi, w) in nodes.clone() {
                    let px = k.px0 + k.px1 * xi;
                    let g1 = k.g10 + xi;
                    let g2 = j3 * xi;
                    if terms.buoyancy {
                        out.buoyancy[1] += k.buoy_k * w * px;
                        out.buoyancy[2] += k.buoy_k * w * j3 * k.px1 * xi;
                    }
                    if terms.added_mass {
                        out.added_mass[0][0] += k.am_k * w * px * px;
                        out.added_mass[1][1] += k.am_k * w * g1 * g1;
                        out.added_mass[1][2] += k.am_k * w * g1 * g2;
                        out.added_mass[2][1] += k.am_k * w * g1 * g2;
                        out.added_mass[2][2] += k.am_k * w * g2 * g2;
                    }
                }
                if terms.drag {
                    out.drag = math::axpy(&out.drag, k.drag_k, &k.drag_sums(dq, nodes));
                }
            }
        }
    }
    out
}

/// `exp(arg)` memoised for one argument: the operating-point factors exp(αp p) of the seal's
/// bf(p) and μ(p, T) of the oil are computed when the environment is set, not every step.
///
/// A lookup hits only when the argument computed from the current fields equals the stored one
/// bit for bit, so a model whose `pub` fields (`env`, `params`) were changed directly stays
/// exact: it just evaluates `exp` again until `set_environment` refreshes the memo.
#[derive(Clone, Copy, Debug)]
struct ExpMemo {
    arg: f64,
    value: f64,
}

impl ExpMemo {
    fn new(arg: f64) -> Self {
        ExpMemo {
            arg,
            value: math::exp(arg),
        }
    }

    #[inline]
    fn exp(&self, arg: f64) -> f64 {
        if arg == self.arg {
            self.value
        } else {
            math::exp(arg)
        }
    }
}

/// The memoised pressure (and temperature) factors of the three joints' τf and τs.
#[derive(Clone, Copy, Debug)]
struct PressureFactors {
    seal: [ExpMemo; 3],
    oil: [ExpMemo; 3],
}

/// A memo carries no state of its own (it reproduces `exp` of the fields exactly), so it never
/// makes two models unequal.
impl PartialEq for PressureFactors {
    fn eq(&self, _other: &Self) -> bool {
        true
    }
}

impl PressureFactors {
    fn new(params: &UnderwaterParams, env: &Environment) -> Self {
        let p = env.pressure_mpa;
        PressureFactors {
            seal: core::array::from_fn(|j| match &params.seal[j] {
                SealModel::Parametric(s) => ExpMemo::new(s.pressure_exponent(p)),
                SealModel::Table(_) => ExpMemo::new(0.0),
            }),
            oil: core::array::from_fn(|j| match &params.oil[j] {
                OilModel::Parametric(o) => ExpMemo::new(o.exponent(p, env.temperature_c)),
                OilModel::Table(_) => ExpMemo::new(0.0),
            }),
        }
    }
}

/// The joint torques τf (seal) and τs (oil) [N·m] of all joints at `dq` [rad/s] in `env`
/// (DISTURBANCES.md "Dynamic seal resistance τf", "Compensation-oil viscous resistance τs").
#[inline]
pub fn joint_resistance(params: &UnderwaterParams, dq: &Vec3, env: &Environment) -> (Vec3, Vec3) {
    let mut tf = ZERO3;
    let mut ts = ZERO3;
    for j in 0..3 {
        tf[j] = params.seal[j].torque(dq[j], env);
        ts[j] = params.oil[j].torque(dq[j], env);
    }
    (tf, ts)
}

/// [`joint_resistance`] with the operating-point factors from `memo`: bit-identical.
#[inline]
fn joint_resistance_memo(
    params: &UnderwaterParams,
    dq: &Vec3,
    env: &Environment,
    memo: &PressureFactors,
) -> (Vec3, Vec3) {
    let p = env.pressure_mpa;
    let mut tf = ZERO3;
    let mut ts = ZERO3;
    for j in 0..3 {
        tf[j] = match &params.seal[j] {
            SealModel::Parametric(s) => {
                s.torque_with(dq[j], p, memo.seal[j].exp(s.pressure_exponent(p)))
            }
            SealModel::Table(t) => t.eval(dq[j], p),
        };
        ts[j] = match &params.oil[j] {
            OilModel::Parametric(o) => {
                let e = memo.oil[j].exp(o.exponent(p, env.temperature_c));
                o.coefficient_with(e) * dq[j]
            }
            OilModel::Table(t) => t.eval(dq[j], p),
        };
    }
    (tf, ts)
}

/// How the controller's nominal model derives from the true one (eq. 4's "testing errors").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalSplit {
    /// τfn = `seal_factor` × τf [1]; 0.9 by default. Allowed [0, 2].
    pub seal_factor: f64,
    /// τsn = `oil_factor` × τs [1]; 0.9 by default. Allowed [0, 2].
    pub oil_factor: f64,
    /// τwn = `hydro_factor` × (drag + buoyancy) with the true CD and geometry [1]; 1.0 by
    /// default. Allowed [0, 2].
    pub hydro_factor: f64,
}

impl NominalSplit {
    /// The default split of DISTURBANCES.md.
    pub const DEFAULT: NominalSplit = NominalSplit {
        seal_factor: 0.9,
        oil_factor: 0.9,
        hydro_factor: 1.0,
    };
    /// Validate the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range(
            "nominal.seal_factor",
            "1",
            "[0, 2]",
            self.seal_factor,
            0.0,
            2.0,
        )?;
        check_range(
            "nominal.oil_factor",
            "1",
            "[0, 2]",
            self.oil_factor,
            0.0,
            2.0,
        )?;
        check_range(
            "nominal.hydro_factor",
            "1",
            "[0, 2]",
            self.hydro_factor,
            0.0,
            2.0,
        )
    }
}

impl Default for NominalSplit {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A nominal model with underwater terms (eqs. 7, 18): `Mn = Mrigid (+ MA)` and bias
/// `Fn = rigid bias + kf τf + ks τs − kw (drag + buoyancy)`.
///
/// The controller never sees q̈, so the added mass can only enter through Mn (where
/// `terms.added_mass` is set, as in `paper-sim-uw`). With `terms = Terms::NONE` it is exactly
/// its rigid part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnderwaterNominal<D> {
    /// The rigid-body nominal model (e.g. `LegParams`).
    pub rigid: D,
    /// The (true) underwater parameters the nominal terms are derived from.
    pub params: UnderwaterParams,
    /// Factors from true to nominal terms.
    pub split: NominalSplit,
    /// Terms included in the nominal model.
    pub terms: Terms,
    /// Current operating point (a run-time input). Change it with
    /// [`UnderwaterNominal::set_environment`] (validated; refreshes the memoised pressure
    /// factors); assigning the field directly is exact too, only slower (see `ExpMemo`).
    pub env: Environment,
    /// Quadrature of the Morison integrals.
    pub quadrature: Quadrature,
    /// exp(αp p) of each seal and μ(p, T)/μref of each oil model at `env`.
    factors: PressureFactors,
}

impl<D> UnderwaterNominal<D> {
    /// Build and validate; `terms`: which underwater terms the controller compensates.
    pub fn new(
        rigid: D,
        params: UnderwaterParams,
        split: NominalSplit,
        terms: Terms,
        env: Environment,
    ) -> Result<Self, ParamError> {
        params.validate()?;
        split.validate()?;
        env.validate()?;
        Ok(Self {
            rigid,
            params,
            split,
            terms,
            env,
            quadrature: Quadrature::GaussLegendre8,
            factors: PressureFactors::new(&params, &env),
        })
    }

    /// Change the operating point (depth, oil temperature) between steps; a rejected `env`
    /// leaves the model unchanged. The pressure factors exp(αp p) of τf and μ(p, T) of τs are
    /// evaluated here, once, instead of in every step.
    pub fn set_environment(&mut self, env: Environment) -> Result<(), ParamError> {
        env.validate()?;
        self.env = env;
        self.factors = PressureFactors::new(&self.params, &env);
        Ok(())
    }
}

impl<D: NominalDynamics> NominalDynamics for UnderwaterNominal<D> {
    fn mass_matrix(&self, q: &Vec3) -> Mat3 {
        let m = self.rigid.mass_matrix(q);
        if !self.terms.added_mass {
            return m;
        }
        let am_only = Terms {
            added_mass: true,
            ..Terms::NONE
        };
        let h = hydro_terms(&self.params.hydro, q, &ZERO3, self.quadrature, am_only);
        math::mat_add(&m, &h.added_mass)
    }

    fn bias(&self, q: &Vec3, dq: &Vec3) -> Vec3 {
        let mut b = self.rigid.bias(q, dq);
        let t = Terms {
            added_mass: false,
            ..self.terms
        };
        if t.any_hydro() {
            let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, t);
            let tw = math::add(&h.drag, &h.buoyancy);
            b = math::axpy(&b, -self.split.hydro_factor, &tw);
        }
        if self.terms.seal || self.terms.oil {
            let (tf, ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
            if self.terms.seal {
                b = math::axpy(&b, self.split.seal_factor, &tf);
            }
            if self.terms.oil {
                b = math::axpy(&b, self.split.oil_factor, &ts);
            }
        }
        b
    }

    /// `mass_matrix` and `bias` from ONE `hydro_terms` pass (one `link_frames`, two point
    /// Jacobians per link) and the rigid model's own `mass_and_bias`. Added mass, drag and
    /// buoyancy accumulate separately in `hydro_terms`, so this is bit-identical to the two calls.
    fn mass_and_bias(&self, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        let (mut m, mut b) = self.rigid.mass_and_bias(q, dq);
        if self.terms.any_hydro() {
            let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, self.terms);
            if self.terms.added_mass {
                m = math::mat_add(&m, &h.added_mass);
            }
            if self.terms.drag || self.terms.buoyancy {
                let tw = math::add(&h.drag, &h.buoyancy);
                b = math::axpy(&b, -self.split.hydro_factor, &tw);
            }
        }
        if self.terms.seal || self.terms.oil {
            let (tf, ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
            if self.terms.seal {
                b = math::axpy(&b, self.split.seal_factor, &tf);
            }
            if self.terms.oil {
                b = math::axpy(&b, self.split.oil_factor, &ts);
            }
        }
        (m, b)
    }
}

/// The true plant dynamics with underwater terms (eq. 3): `M = Mrigid(t) + MA + diag(N² Jm)`,
/// bias `= rigid bias(t) + τf + τs − (drag + buoyancy)`.
///
/// `rotor_inertia` is the reflected rotor (and wave generator) inertia N² Jm per joint
/// [kg·m²] — not in the paper's nominal model; zero switches it off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnderwaterPlant<D> {
    /// The rigid-body true dynamics (possibly time-varying, e.g. the paper's condition (38)).
    pub rigid: D,
    /// True underwater parameters.
    pub params: UnderwaterParams,
    /// Terms included in the plant.
    pub terms: Terms,
    /// Reflected rotor inertia N² Jm per joint [kg·m²]; zero = off.
    pub rotor_inertia: Vec3,
    /// Current operating point (a run-time input). Change it with
    /// [`UnderwaterPlant::set_environment`] (validated; refreshes the memoised pressure
    /// factors); assigning the field directly is exact too, only slower (see `ExpMemo`).
    pub env: Environment,
    /// Quadrature of the Morison integrals.
    pub quadrature: Quadrature,
    /// exp(αp p) of each seal and μ(p, T)/μref of each oil model at `env`.
    factors: PressureFactors,
}

impl<D> UnderwaterPlant<D> {
    /// Build and validate. `rotor_inertia` [kg·m²] per joint must lie in [0, 100].
    pub fn new(
        rigid: D,
        params: UnderwaterParams,
        terms: Terms,
        rotor_inertia: Vec3,
        env: Environment,
    ) -> Result<Self, ParamError> {
        params.validate()?;
        env.validate()?;
        for &j in &rotor_inertia {
            check_range("plant.rotor_inertia", "kg*m^2", "[0, 100]", j, 0.0, 100.0)?;
        }
        Ok(Self {
            rigid,
            params,
            terms,
            rotor_inertia,
            env,
            quadrature: Quadrature::GaussLegendre8,
            factors: PressureFactors::new(&params, &env),
        })
    }

    /// Change the operating point (depth, oil temperature) between steps; a rejected `env`
    /// leaves the model unchanged. The pressure factors of τf and τs are evaluated here, once.
    pub fn set_environment(&mut self, env: Environment) -> Result<(), ParamError> {
        env.validate()?;
        self.env = env;
        self.factors = PressureFactors::new(&self.params, &env);
        Ok(())
    }

    /// The true underwater torques at `(q, dq)`: (τf, τs, τw without added mass, MA).
    pub fn disturbance(&self, q: &Vec3, dq: &Vec3) -> (Vec3, Vec3, Vec3, Mat3) {
        let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, self.terms);
        let (mut tf, mut ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
        if !self.terms.seal {
            tf = ZERO3;
        }
        if !self.terms.oil {
            ts = ZERO3;
        }
        (tf, ts, math::add(&h.drag, &h.buoyancy), h.added_mass)
    }
}

impl<D: PlantDynamics> PlantDynamics for UnderwaterPlant<D> {
    fn mass_matrix(&self, t: f64, q: &Vec3) -> Mat3 {
        let mut m = self.rigid.mass_matrix(t, q);
        if self.terms.added_mass {
            let am_only = Terms {
                added_mass: true,
                ..Terms::NONE
            };
            let h = hydro_terms(&self.params.hydro, q, &ZERO3, self.quadrature, am_only);
            m = math::mat_add(&m, &h.added_mass);
        }
        for j in 0..3 {
            m[j][j] += self.rotor_inertia[j];
        }
        m
    }

    fn bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> Vec3 {
        let mut b = self.rigid.bias(t, q, dq);
        let th = Terms {
            added_mass: false,
            ..self.terms
        };
        if th.any_hydro() {
            let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, th);
            b = math::sub(&b, &math::add(&h.drag, &h.buoyancy));
        }
        if self.terms.seal || self.terms.oil {
            let (tf, ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
            if self.terms.seal {
                b = math::add(&b, &tf);
            }
            if self.terms.oil {
                b = math::add(&b, &ts);
            }
        }
        b
    }

    /// `mass_matrix` and `bias` from ONE `hydro_terms` pass and the rigid plant's own
    /// `mass_and_bias` (the RK4 stages call this); bit-identical to the two calls.
    fn mass_and_bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        let (mut m, mut b) = self.rigid.mass_and_bias(t, q, dq);
        if self.terms.any_hydro() {
            let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, self.terms);
            if self.terms.added_mass {
                m = math::mat_add(&m, &h.added_mass);
            }
            if self.terms.drag || self.terms.buoyancy {
                b = math::sub(&b, &math::add(&h.drag, &h.buoyancy));
            }
        }
        for j in 0..3 {
            m[j][j] += self.rotor_inertia[j];
        }
        if self.terms.seal || self.terms.oil {
            let (tf, ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
            if self.terms.seal {
                b = math::add(&b, &tf);
            }
            if self.terms.oil {
                b = math::add(&b, &ts);
            }
        }
        (m, b)
    }
}
