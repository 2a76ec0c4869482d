//! Underwater disturbance models: hydrodynamics τw, dynamic seal resistance τf and
//! compensation-oil viscous resistance τs of eq. (3), `τ = M q̈ + C q̇ + G + τf + τs − τw + d`,
//! with the nominal/true split of eq. (4).
//!
//! The paper takes τf and τs from bench tables (its Figs. 3–4) and τw from fitted hydrodynamic
//! parameters of another article; neither is available, so the defaults here are the project's
//! (docs/disturbances.md): physically grounded forms with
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
//! Pressure p \[MPa\] and oil temperature T [°C] are run-time inputs ([`Environment`]), held in the
//! model and changeable between steps ([`UnderwaterNominal::set_environment`]).
//!
//! Everything is `Copy`, `no_std`, allocation-free; evaluation never fails once the parameters
//! have been validated (`validate()` names the field, its unit and the allowed range).

mod hydro;
mod nominal;
mod params;
mod resistance;

pub use hydro::*;
pub use nominal::*;
pub use params::*;
pub use resistance::*;

/// The core's parameter error, defined in [`crate::error`] (the interval is its `allowed`).
pub use crate::error::ParamError;
