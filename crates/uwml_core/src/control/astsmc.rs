//! ASTSMC-ESO: adaptive super-twisting sliding-mode control with the ESO, eqs. (13)–(36), with
//! the typo resolutions of docs/control.md and the discretisation of docs/discretisation.md.
//!
//! ```text
//! e1 = q_ref − q,  e2 = q̇_ref − q̇,  s = e2 + λ1 e1                       (13)–(15)
//! τ   = τeq + τsw                                                          (17)
//! τeq = Mn (q̈_ref + λ1 e2 − x̂3) + Fn(q, q̇)                                (18)
//! τsw = Mn [α |s|^½ sign(s) + k1 s − ξ − φ],   ξ̇ = −β sign(s) − k2 s        (20), −φ per (A4)
//! α = √L α0,  β = L β0,  k1 = L k10,  k2 = L² k20                          (21)
//! φ = −L̇ s / L, L̇ from (33) (never a numerical derivative)
//! u̇eq = (β sign(s) − ueq) / Tlp                                            (31)
//! L = max(l0 + l, ε),  l̇ = −(ρ0 + ρ) sign(δ),  δ = L − |ueq|/(a β0) − ε      (32), (33), (35)
//! ρ̇ = γ |δ| if |δ| > δ0 else 0                                             (34), (36)
//! ```
//!
//! All element-wise per joint; `sign(0) = 0`; initial `ξ = ueq = l = ρ = 0`, so `L(0) = l0`.

use super::eso::{Eso, EsoGains, EsoState};
use super::{
    check, inputs_finite, limit_torque, AppliedTorque, ControlOutput, Controller, ObserverInit,
    ParamError, Reference, RunOptions,
};
use crate::dynamics::NominalDynamics;
use crate::math::{abs, add, mat_vec, sign, solve_spd_adj, sqrt, sub, Vec3};

/// ASTSMC-ESO parameters (`Copy`). Build a controller with [`AstSmcEso::new`], which validates.
/// Units: `L` and everything multiplying it are treated as dimensionless scalings of the
/// super-twisting gains, whose units are those of `s` [rad/s] and of the bracket of (20) [rad/s²].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AstSmcEsoParams {
    /// Control period `h` \[s\] (default 1 ms).
    pub h: f64,
    /// ESO bandwidth `ω0` [rad/s] (paper: 60).
    pub omega0: f64,
    /// Sliding-surface slope `λ1` (15) [1/s].
    pub lambda1: Vec3,
    /// Linear gain `k10` (21) [1/s].
    pub k10: Vec3,
    /// Integral linear gain `k20` (21) [1/s²].
    pub k20: Vec3,
    /// Super-twisting gain `α0` (21) [rad^½/s^3/2].
    pub alpha0: Vec3,
    /// Integral switching gain `β0` (21) [rad/s³].
    pub beta0: Vec3,
    /// Low-pass time constant `Tlp` of (31) (the paper's `τ`) \[s\].
    pub t_lp: Vec3,
    /// `a` of (35), `0 < a < 1/β0` for the certificate \[1\].
    pub a: Vec3,
    /// Initial adaptive value `l0` (32) \[1\].
    pub l0: Vec3,
    /// First-layer adaptation rate `ρ0` (33) [1/s].
    pub rho0: Vec3,
    /// Second-layer adaptation gain `γ` (34) [1/s²].
    pub gamma: Vec3,
    /// Dead zone `δ0` of (36) \[1\].
    pub delta0: Vec3,
    /// `ε` of (35), also the floor of `L` \[1\].
    pub epsilon: Vec3,
    /// Observer initialisation (docs/discretisation.md).
    pub observer_init: ObserverInit,
    /// Actuation delay in periods, 0 or 1 (docs/discretisation.md).
    pub delay_periods: u8,
    /// Symmetric torque limit per joint [N·m]; `None` = unlimited.
    pub tau_max: Option<Vec3>,
}

impl AstSmcEsoParams {
    /// Table 3 (the paper's simulation, Section 5) with `ω0 = 60`, `h = 1 ms`, measured observer
    /// initialisation (the `paper-sim` scenario switches to `zero`), no delay, no torque limit.
    pub const fn table3() -> Self {
        AstSmcEsoParams {
            h: 1e-3,
            omega0: 60.0,
            lambda1: [400.0, 800.0, 800.0],
            k10: [12.0, 20.0, 4.0],
            k20: [200.0, 200.0, 200.0],
            alpha0: [6.32, 6.32, 8.94],
            beta0: [5.0, 5.0, 10.0],
            t_lp: [0.01, 0.01, 0.01],
            a: [0.86, 0.86, 0.86],
            l0: [0.5, 0.5, 0.5],
            rho0: [0.5, 0.5, 0.5],
            gamma: [0.002, 0.002, 0.002],
            delta0: [50.0, 50.0, 50.0],
            epsilon: [0.1, 0.1, 0.1],
            observer_init: ObserverInit::Measured,
            delay_periods: 0,
            tau_max: None,
        }
    }

    /// Table 6 (the paper's experiment, Section 6) with `ω0 = 60` (Table 6 gives none, docs/control.md).
    pub const fn table6() -> Self {
        AstSmcEsoParams {
            h: 1e-3,
            omega0: 60.0,
            lambda1: [400.0, 600.0, 600.0],
            k10: [10.0, 20.0, 8.0],
            k20: [100.0, 100.0, 100.0],
            alpha0: [6.32, 6.32, 8.94],
            beta0: [5.0, 5.0, 10.0],
            t_lp: [0.01, 0.01, 0.01],
            a: [0.19, 0.19, 0.38],
            l0: [0.5, 0.5, 0.5],
            rho0: [0.5, 0.5, 0.5],
            gamma: [0.005, 0.005, 0.005],
            delta0: [80.0, 80.0, 80.0],
            epsilon: [0.1, 0.1, 0.1],
            observer_init: ObserverInit::Measured,
            delay_periods: 0,
            tau_max: None,
        }
    }

    /// Check every field: finite, positive where (21)–(36) need it, `h > 0`, delay 0/1.
    /// The certificate conditions of Theorem 2 are not checked here — see
    /// [`validate_gains`](super::validate_gains), which reports and never refuses.
    pub fn validate(&self) -> Result<(), ParamError> {
        check::common(self.h, self.delay_periods, &self.tau_max)?;
        check::positive("omega0", "rad/s", self.omega0)?;
        check::positive3("lambda1", "1/s", &self.lambda1)?;
        check::positive3("k10", "1/s", &self.k10)?;
        check::positive3("k20", "1/s²", &self.k20)?;
        check::positive3("alpha0", "rad^½/s^3/2", &self.alpha0)?;
        check::positive3("beta0", "rad/s³", &self.beta0)?;
        check::positive3("t_lp", "s", &self.t_lp)?;
        check::positive3("a", "1", &self.a)?;
        check::positive3("l0", "1", &self.l0)?;
        check::positive3("rho0", "1/s", &self.rho0)?;
        check::positive3("gamma", "1/s²", &self.gamma)?;
        check::nonneg3("delta0", "1", &self.delta0)?;
        check::positive3("epsilon", "1", &self.epsilon)?;
        Ok(())
    }
}

impl Default for AstSmcEsoParams {
    fn default() -> Self {
        Self::table3()
    }
}

/// ASTSMC-ESO state: the observer and the super-twisting / adaptive integrators.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AstSmcEsoState {
    /// Observer.
    pub eso: EsoState,
    /// Super-twisting integral `ξ` (20) [rad/s²].
    pub xi: Vec3,
    /// Filtered equivalent control `ueq` (31) [rad/s³].
    pub ueq: Vec3,
    /// First-layer adaptive state `l` (32), `L = max(l0 + l, ε)` \[1\].
    pub l: Vec3,
    /// Second-layer adaptive state `ρ` (34) [1/s].
    pub rho: Vec3,
    /// Torque applied over the last periods, for the observer.
    pub applied: AppliedTorque,
}

/// The per-joint adaptive quantities at one step, from the states at k (eqs. 21, 32–36).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptation {
    /// `L = max(l0 + l, ε)` \[1\].
    pub l_gain: f64,
    /// `δ = L − |ueq|/(a β0) − ε` (35) \[1\].
    pub delta: f64,
    /// `l̇ = −(ρ0 + ρ) sign(δ)` (33) [1/s].
    pub l_dot: f64,
    /// `L̇`: `l̇`, or 0 while the floor `ε` holds `L` (l0 + l below ε, or at it and falling) [1/s].
    pub big_l_dot: f64,
    /// `ρ̇` (34)/(36) [1/s²].
    pub rho_dot: f64,
}

/// Parameter-only quantities of the step, computed once whenever the parameters are set so the
/// 1 kHz step multiplies instead of dividing (each is a rounding-level change of the same law).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Derived {
    /// `1/(a β0)` of (35) [1].
    inv_a_beta0: Vec3,
    /// `h/Tlp` of the Euler step of (31) [1].
    h_over_tlp: Vec3,
    /// The observer's gains times `h` (docs/discretisation.md step 1).
    eso: EsoGains,
}

impl Derived {
    fn of(p: &AstSmcEsoParams) -> Self {
        Derived {
            inv_a_beta0: core::array::from_fn(|i| 1.0 / (p.a[i] * p.beta0[i])),
            h_over_tlp: core::array::from_fn(|i| p.h / p.t_lp[i]),
            eso: Eso {
                omega0: p.omega0,
                h: p.h,
            }
            .gains(),
        }
    }
}

/// ASTSMC-ESO with nominal model `N`.
#[derive(Clone, Debug)]
pub struct AstSmcEso<N: NominalDynamics> {
    params: AstSmcEsoParams,
    /// Always `Derived::of(&params)`: every assignment to `params` goes through `set_valid`.
    derived: Derived,
    /// Controller state (public for snapshots and tests; `reset()` restores the initial one).
    pub state: AstSmcEsoState,
    model: N,
}

impl<N: NominalDynamics> AstSmcEso<N> {
    /// Validate `params` and build the controller in its initial state.
    pub fn new(params: AstSmcEsoParams, model: N) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(AstSmcEso {
            params,
            derived: Derived::of(&params),
            state: AstSmcEsoState::default(),
            model,
        })
    }
    /// Store already validated parameters together with their derived constants.
    fn set_valid(&mut self, params: AstSmcEsoParams) {
        self.params = params;
        self.derived = Derived::of(&params);
    }
    /// The parameters.
    pub fn params(&self) -> &AstSmcEsoParams {
        &self.params
    }
    /// The nominal model.
    pub fn model(&self) -> &N {
        &self.model
    }
    /// Swap gains bumplessly (the state is kept); the new parameters are validated first.
    pub fn set_params(&mut self, params: AstSmcEsoParams) -> Result<(), ParamError> {
        params.validate()?;
        self.set_valid(params);
        Ok(())
    }

    /// The adaptive quantities of joint `i` from the current state (eqs. 32–36).
    #[inline]
    pub fn adaptation(&self, i: usize) -> Adaptation {
        adapt(&self.params, &self.derived, &self.state, i)
    }
}

/// The adaptive quantities of joint `i` from the state at k (eqs. 32–36); what
/// [`AstSmcEso::adaptation`] returns and the step uses.
#[inline(always)]
fn adapt(p: &AstSmcEsoParams, d: &Derived, st: &AstSmcEsoState, i: usize) -> Adaptation {
    let raw = p.l0[i] + st.l[i];
    let l_gain = raw.max(p.epsilon[i]);
    let delta = l_gain - abs(st.ueq[i]) * d.inv_a_beta0[i] - p.epsilon[i];
    let l_dot = -(p.rho0[i] + st.rho[i]) * sign(delta);
    // L̇ is the rate of L itself: zero while the floor ε holds (l0 + l < ε, or = ε and l
    // falling), otherwise l̇ of (33).
    let big_l_dot = if raw > p.epsilon[i] || (raw == p.epsilon[i] && l_dot > 0.0) {
        l_dot
    } else {
        0.0
    };
    let rho_dot = if abs(delta) > p.delta0[i] {
        p.gamma[i] * abs(delta)
    } else {
        0.0
    };
    Adaptation {
        l_gain,
        delta,
        l_dot,
        big_l_dot,
        rho_dot,
    }
}

impl<N: NominalDynamics> Controller for AstSmcEso<N> {
    #[inline]
    fn step_into(&mut self, q: &Vec3, dq: &Vec3, r: &Reference, out: &mut ControlOutput) {
        if !inputs_finite(q, dq, r) {
            *out = ControlOutput::fault();
            return;
        }
        // By reference: copying the parameters (~300 bytes) cost a memcpy per step.
        let p = &self.params;
        // One call: models that share work between Mn and Fn (the rigid leg's trigonometry,
        // the underwater model's quadrature) do it once per step.
        let (mn, f) = self.model.mass_and_bias(q, dq);

        // 1. Observer (docs/discretisation.md): τa is the limited output applied over [k−1, k]. Its model term
        // only moves x̂2, so the solve is off the torque's dependency chain.
        let tau_a = self.state.applied.applied(p.delay_periods);
        // A nominal inertia that is not positive definite cannot come from a rigid body; if a
        // model ever returns one, the observer runs without its model term rather than fail.
        Eso::update_with(
            &self.derived.eso,
            &mut self.state.eso,
            p.observer_init,
            q,
            dq,
            || solve_spd_adj(&mn, &sub(&tau_a, &f)).unwrap_or([0.0; 3]),
        );
        let x3 = self.state.eso.x[2];

        // 2. Control law at k, and 3. the forward-Euler advance of ueq, ρ, l, ξ to k+1 in the
        // same pass: each joint's update reads only that joint's values at k (its adaptation
        // below, s, the state before the write), never the torque, except for the anti-windup
        // gate, which needs the saturation of step k — so the gated integrators (ρ, l, ξ) move
        // after the limit, the ungated one (ueq) here.
        let st = &mut self.state;
        let h = p.h;
        let mut w = [0.0; 3]; // (q̈_ref + λ1 e2 − x̂3) of (18) plus the bracket of (20) [rad/s²]
        let mut xi_dot = [0.0; 3];
        let mut l_dot = [0.0; 3];
        let mut rho_dot = [0.0; 3];
        for i in 0..3 {
            let e1 = r.q[i] - q[i];
            let e2 = r.dq[i] - dq[i];
            let s = e2 + p.lambda1[i] * e1;
            let sg = sign(s);
            let ad = adapt(p, &self.derived, st, i);
            let big_l = ad.l_gain;
            // α |s|^½ sign(s) with α = √L α0 (21) is α0 √(L |s|) sign(s): one root, not two.
            let st_term = p.alpha0[i] * sqrt(big_l * abs(s)) * sg;
            // k1 s − ξ − φ with k1 = L k10 (21) and −φ = +(L̇/L) s: the sign fixed by (A4),
            // which makes ∂V/∂L·L̇ + ∂V/∂s·φ vanish.
            let lin = (big_l * p.k10[i] + ad.big_l_dot / big_l) * s;
            let v = st_term + lin - st.xi[i];
            let acc = r.ddq[i] + p.lambda1[i] * e2 - x3[i];
            w[i] = acc + v;
            // β sign(s) with β = L β0, k2 = L² k20 (21).
            let beta_sg = big_l * p.beta0[i] * sg;
            let k2 = big_l * big_l * p.k20[i];
            // ueq += h (β sign(s) − ueq) / Tlp (31)
            st.ueq[i] += (beta_sg - st.ueq[i]) * self.derived.h_over_tlp[i];
            xi_dot[i] = -beta_sg - k2 * s;
            l_dot[i] = ad.l_dot;
            rho_dot[i] = ad.rho_dot;
            out.s[i] = s;
            out.l_gain[i] = big_l;
        }
        // τ = τeq + τsw = Mn (acc + v) + Fn (17), (18), (20): one product with Mn, not two.
        out.tau_unlimited = add(&mat_vec(&mn, &w), &f);
        let (tau, sat) = if p.tau_max.is_none() {
            // No limit (paper-sim, the benches): nothing saturates, every integrator moves —
            // the gated branch below with sat = 0, without its per-joint tests.
            for i in 0..3 {
                st.rho[i] += h * rho_dot[i];
                st.l[i] += h * l_dot[i];
                st.xi[i] += h * xi_dot[i];
            }
            (out.tau_unlimited, [0; 3])
        } else {
            let (tau, sat) = limit_torque(&out.tau_unlimited, &p.tau_max);
            // Anti-windup: on a saturated joint an integrator is not moved in the direction
            // that deepens the saturation (τ_i falls with ξ_i through the positive diagonal of
            // Mn; larger L and ρ enlarge every switching gain, so they are not raised while
            // saturated).
            for i in 0..3 {
                if sat[i] == 0 {
                    st.rho[i] += h * rho_dot[i];
                }
                if sat[i] == 0 || l_dot[i] < 0.0 {
                    st.l[i] += h * l_dot[i];
                }
                let deepens = (sat[i] > 0 && xi_dot[i] < 0.0) || (sat[i] < 0 && xi_dot[i] > 0.0);
                if !deepens {
                    st.xi[i] += h * xi_dot[i];
                }
            }
            (tau, sat)
        };
        st.applied.push(&tau);
        out.x_hat = st.eso.x;
        out.finish(tau, sat);
    }

    fn reset(&mut self) {
        self.state = AstSmcEsoState::default();
    }
    fn period(&self) -> f64 {
        self.params.h
    }
    fn delay_periods(&self) -> u8 {
        self.params.delay_periods
    }
    fn set_run_options(&mut self, o: &RunOptions) -> Result<(), ParamError> {
        let mut p = self.params;
        p.observer_init = o.observer_init;
        p.delay_periods = o.delay_periods;
        p.tau_max = o.tau_max;
        p.validate()?;
        self.set_valid(p);
        self.reset();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::leg::{LegParams, RigidLeg};
    use crate::math::is_finite3;

    /// The branchy definition `inputs_finite` replaces.
    fn each_finite(q: &Vec3, dq: &Vec3, r: &Reference) -> bool {
        is_finite3(q)
            && is_finite3(dq)
            && is_finite3(&r.q)
            && is_finite3(&r.dq)
            && is_finite3(&r.ddq)
    }

    #[test]
    fn inputs_finite_agrees_with_is_finite() {
        let specials = [
            0.0,
            -0.0,
            1.0,
            -3.5,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let base = [0.1, -0.2, 0.3];
        for slot in 0..15 {
            for &v in &specials {
                let mut a = [base; 5];
                a[slot / 3][slot % 3] = v;
                let r = Reference {
                    q: a[2],
                    dq: a[3],
                    ddq: a[4],
                };
                assert_eq!(
                    inputs_finite(&a[0], &a[1], &r),
                    each_finite(&a[0], &a[1], &r),
                    "slot {slot}, value {v}"
                );
            }
        }
        // Every value huge: the terms are all zero, so no overflow to ∞ in the sum.
        let big = [f64::MAX; 3];
        let r = Reference {
            q: big,
            dq: big,
            ddq: big,
        };
        assert!(inputs_finite(&big, &big, &r));
    }

    #[test]
    fn derived_constants_follow_set_params_and_run_options() {
        let mut c =
            AstSmcEso::new(AstSmcEsoParams::table3(), RigidLeg::new(LegParams::paper())).unwrap();
        assert_eq!(c.derived, Derived::of(c.params()));
        c.state.ueq = [3.0, -2.0, 4.0];
        let mut p = AstSmcEsoParams::table6();
        p.h = 2e-3;
        p.omega0 = 40.0;
        c.set_params(p).unwrap();
        assert_eq!(c.derived, Derived::of(&p));
        for i in 0..3 {
            // δ (35) with the new a and β0, as printed (division, not the stored reciprocal)
            let l = p.l0[i];
            let expect = l - c.state.ueq[i].abs() / (p.a[i] * p.beta0[i]) - p.epsilon[i];
            assert!((c.adaptation(i).delta - expect).abs() <= 1e-12 * expect.abs().max(1.0));
        }
        // a rejected parameter set leaves both the parameters and the derived constants alone
        let mut bad = p;
        bad.t_lp[1] = 0.0;
        assert!(c.set_params(bad).is_err());
        assert_eq!(c.derived, Derived::of(&p));
        let o = RunOptions {
            observer_init: ObserverInit::Zero,
            delay_periods: 1,
            tau_max: Some([50.0; 3]),
        };
        c.set_run_options(&o).unwrap();
        assert_eq!(c.derived, Derived::of(c.params()));
        let g = c.derived.eso;
        assert_eq!((g.h, g.h_g3), (2e-3, 2e-3 * 40.0 * 40.0 * 40.0));
    }
}
