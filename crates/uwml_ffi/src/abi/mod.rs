//! The `extern "C"` functions and the fixed-size controller states.
//!
//! Each controller's state (`UwmlAstSmcEso`, ...) is a plain array of `uint64_t` words that
//! holds a `Slot`: a magic word (which controller, which ABI major version), the core's
//! controller with its nominal model, and the last step's output (the diagnostics). Its size is
//! fixed per ABI major version, with headroom, and checked at compile time against the Rust type.
//!
//! Calling rules (docs/plc.md): `*_init` before anything else; then `*_step` once per cycle. All
//! functions run in bounded time, never allocate, never block and never panic; the state is not
//! shared between threads by the library (one state per task; calls on one state must not run
//! concurrently).
//!
//! This module holds the slot and the generic `init`/`step`/... helpers every controller shares;
//! each controller's `extern "C"` block and state type are in their own submodule, the reference
//! gait and the rigid plant in `paper`, all re-exported here (the paths are unchanged).

use crate::codes::*;
use crate::params::*;
use core::mem::size_of;
use uwml_core::control::{
    Afsmc, AfsmcParams, AstSmcEso, AstSmcEsoParams, ControlOutput, Controller, Reference, Smc,
    SmcEso, SmcEsoParams, SmcParams,
};
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_core::math::{Mat3, Vec3};
use uwml_core::underwater::{
    Environment, NominalSplit, Terms, UnderwaterNominal, UnderwaterParams,
};

/// The nominal model every ABI controller compensates: the paper leg's rigid model (Table 2),
/// or that model plus the underwater terms selected by `*_set_underwater`. After `init` it is
/// the rigid one, the paper-sim controller's model, bit for bit. An enum rather than
/// `UnderwaterNominal` with no terms so the rigid step inlines the rigid model exactly as the
/// Rust controller `AstSmcEso<RigidLeg>` does (the wrapper's call cost ~15 % of the step).
// No boxing of the large variant (clippy's suggestion): there is no allocator, and the state's
// fixed size is the point.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Model {
    /// The rigid paper leg only.
    Rigid(RigidLeg),
    /// The rigid paper leg plus nominal underwater terms (docs/disturbances.md).
    Underwater(UnderwaterNominal<RigidLeg>),
}

impl NominalDynamics for Model {
    fn mass_matrix(&self, q: &Vec3) -> Mat3 {
        match self {
            Model::Rigid(m) => NominalDynamics::mass_matrix(m, q),
            Model::Underwater(m) => m.mass_matrix(q),
        }
    }
    fn bias(&self, q: &Vec3, dq: &Vec3) -> Vec3 {
        match self {
            Model::Rigid(m) => m.bias(q, dq),
            Model::Underwater(m) => m.bias(q, dq),
        }
    }
    #[inline(always)]
    fn mass_and_bias(&self, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        match self {
            Model::Rigid(m) => m.mass_and_bias(q, dq),
            Model::Underwater(m) => m.mass_and_bias(q, dq),
        }
    }
}

/// Words of `UwmlAstSmcEso` (8 bytes each). Fixed for ABI major version 1.
pub const UWML_ASTSMC_ESO_WORDS: usize = 1536;
/// Words of `UwmlSmcEso`.
pub const UWML_SMC_ESO_WORDS: usize = 1536;
/// Words of `UwmlSmc`.
pub const UWML_SMC_WORDS: usize = 1536;
/// Words of `UwmlAfsmc`.
pub const UWML_AFSMC_WORDS: usize = 1536;

/// Diagnostics of the last step (`*_diagnostics`). NaN where a controller has no such quantity
/// (`x_hat` of SMC and AFSMC, `l_gain` of all but ASTSMC-ESO) and before the first step.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UwmlDiagnostics {
    /// Torque command after the limit `[N.m]` (what the last step wrote).
    pub tau: [f64; 3],
    /// Torque before the limit `[N.m]`.
    pub tau_unlimited: [f64; 3],
    /// Sliding variable `s = e2 + lambda1 e1` (15) `[rad/s]`.
    pub s: [f64; 3],
    /// Observer state after its update, rows `x_hat1` `[rad]`, `x_hat2` `[rad/s]`, `x_hat3` `[rad/s^2]`.
    pub x_hat: [[f64; 3]; 3],
    /// Adaptive function `L = max(l0 + l, epsilon)` (32) `[1]`.
    pub l_gain: [f64; 3],
    /// Operating point of the underwater terms: pressure `[MPa]`.
    pub pressure_mpa: f64,
    /// Operating point of the underwater terms: oil temperature `[degC]`.
    pub temperature_c: f64,
    /// Steps since `init` (wraps at 2^64).
    pub steps: u64,
    /// Return code of the last step.
    pub last_code: i32,
    /// `UWML_TERM_*` bits of the nominal model (0 = rigid only).
    pub underwater_terms: u32,
    /// Per joint: 1 if the torque limit clipped the last output.
    pub saturated: [u8; 3],
    /// 1 if the last step refused a non-finite input (zero torque, no state moved).
    pub input_fault: u8,
    /// Explicit tail padding (zeros), for PLC mirrors of the struct.
    pub _reserved: [u8; 4],
}

/// What a state's words hold. `repr(C)` so the magic word is at offset 0 whatever `C` is.
#[repr(C)]
pub(crate) struct Slot<C> {
    magic: u64,
    steps: u64,
    last_code: i32,
    terms: u32,
    env: Environment,
    out: ControlOutput,
    ctrl: C,
}

/// A core controller as the ABI drives it.
pub(crate) trait FfiController: Controller + Sized {
    /// The C parameter struct.
    type P: CParams;
    /// Magic word of an initialised state: `"UWML"`, ABI major, controller id.
    const MAGIC: u64;
    /// Validate and build (state initial).
    fn build(p: <Self::P as CParams>::Core, m: Model) -> Result<Self, i32>;
    /// The parameters.
    fn core_params(&self) -> <Self::P as CParams>::Core;
    /// The same controller state with other parameters and model (validated; `self` unchanged
    /// on error): the bumpless change.
    fn rebuild(&self, p: <Self::P as CParams>::Core, m: Model) -> Result<Self, i32>;
}

const fn magic(id: u64) -> u64 {
    (0x554D_4C00 << 32) | ((UWML_ABI_VERSION_MAJOR as u64) << 16) | id
}

macro_rules! ffi_controller {
    ($ty:ident, $p:ty, $core:ty, $id:expr) => {
        impl FfiController for $ty<Model> {
            type P = $p;
            const MAGIC: u64 = magic($id);
            fn build(p: $core, m: Model) -> Result<Self, i32> {
                $ty::new(p, m).map_err(|e| param_code(e.field))
            }
            fn core_params(&self) -> $core {
                *self.params()
            }
            fn rebuild(&self, p: $core, m: Model) -> Result<Self, i32> {
                let mut c = Self::build(p, m)?;
                c.state = self.state;
                Ok(c)
            }
        }
    };
}
ffi_controller!(AstSmcEso, UwmlAstSmcEsoParams, AstSmcEsoParams, 1);
ffi_controller!(SmcEso, UwmlSmcEsoParams, SmcEsoParams, 2);
ffi_controller!(Smc, UwmlSmcParams, SmcParams, 3);
ffi_controller!(Afsmc, UwmlAfsmcParams, AfsmcParams, 4);

fn terms_of(mask: u32) -> Terms {
    Terms {
        drag: mask & UWML_TERM_DRAG != 0,
        buoyancy: mask & UWML_TERM_BUOYANCY != 0,
        added_mass: mask & UWML_TERM_ADDED_MASS != 0,
        seal: mask & UWML_TERM_SEAL != 0,
        oil: mask & UWML_TERM_OIL != 0,
    }
}

fn model(mask: u32, env: Environment) -> Result<Model, i32> {
    if mask & !UWML_TERMS_ALL != 0 {
        return Err(UWML_E_TERMS);
    }
    // The operating point is validated even when no term uses it, so it is always in range.
    let uw = UnderwaterNominal::new(
        RigidLeg::new(LegParams::paper()),
        UnderwaterParams::DEFAULT,
        NominalSplit::DEFAULT,
        terms_of(mask),
        env,
    )
    .map_err(|e| param_code(e.field))?;
    Ok(if mask == 0 {
        Model::Rigid(uw.rigid)
    } else {
        Model::Underwater(uw)
    })
}

const NAN3: Vec3 = [f64::NAN; 3];

fn initial_output() -> ControlOutput {
    ControlOutput {
        tau: [0.0; 3],
        tau_unlimited: [0.0; 3],
        s: NAN3,
        x_hat: [NAN3; 3],
        l_gain: NAN3,
        saturated: [false; 3],
        input_fault: false,
    }
}

/// `x . 0` is 0 for finite x and NaN otherwise (as the core's input check).
#[inline(always)]
fn finite3(v: &Vec3) -> bool {
    (v[0] * 0.0 + v[1] * 0.0) + v[2] * 0.0 == 0.0
}

/// Read three doubles.
///
/// # Safety
/// `p` is non-null, aligned for `f64` and points to three readable `f64`.
#[inline(always)]
unsafe fn read3(p: *const f64) -> Vec3 {
    // SAFETY: the caller guarantees three readable, aligned f64; `[f64; 3]` has f64's alignment.
    unsafe { core::ptr::read(p.cast::<Vec3>()) }
}

/// Write three doubles.
///
/// # Safety
/// `p` is non-null, aligned for `f64` and points to three writable `f64`.
#[inline(always)]
unsafe fn write3(p: *mut f64, v: Vec3) {
    // SAFETY: as `read3`, for writing.
    unsafe { core::ptr::write(p.cast::<Vec3>(), v) }
}

/// The initialised slot behind `p`, or `None` if `p` is null or not initialised for `C`.
///
/// # Safety
/// `p` is null or points to a state of `C`'s size that the caller may read and write
/// exclusively for the returned lifetime (the header's calling rules).
#[inline(always)]
unsafe fn slot_mut<'a, C: FfiController>(p: *mut Slot<C>) -> Option<&'a mut Slot<C>> {
    if p.is_null() {
        return None;
    }
    // SAFETY: non-null, aligned (the state type's alignment is u64's, checked >= the slot's at
    // compile time), and the first word is a plain u64 whatever the words hold.
    let m = unsafe { core::ptr::read(p.cast::<u64>()) };
    if m != C::MAGIC {
        return None;
    }
    // SAFETY: the magic word is only written by `init`, together with a valid `Slot<C>`
    // (ptr::write of a whole slot), so the words hold a valid `Slot<C>`; exclusive access is the
    // caller's guarantee.
    Some(unsafe { &mut *p })
}

/// Shared-access variant of [`slot_mut`].
///
/// # Safety
/// As [`slot_mut`], for reading.
#[inline(always)]
unsafe fn slot_ref<'a, C: FfiController>(p: *const Slot<C>) -> Option<&'a Slot<C>> {
    if p.is_null() {
        return None;
    }
    // SAFETY: as in `slot_mut`.
    let m = unsafe { core::ptr::read(p.cast::<u64>()) };
    if m != C::MAGIC {
        return None;
    }
    // SAFETY: as in `slot_mut`.
    Some(unsafe { &*p })
}

/// Copy the preset `p` into `out`.
///
/// # Safety
/// `out` is null or points to a writable `C::P`.
unsafe fn preset<P: CParams>(out: *mut P, p: &P::Core) -> i32 {
    if out.is_null() {
        return UWML_E_NULL;
    }
    // SAFETY: non-null; writable and aligned by the caller's contract.
    unsafe { core::ptr::write(out, P::from_core(p)) };
    UWML_OK
}

/// Read and convert the parameters behind `p`.
///
/// # Safety
/// `p` is null or points to a readable `P`.
unsafe fn read_params<P: CParams>(p: *const P) -> Result<P::Core, i32> {
    if p.is_null() {
        return Err(UWML_E_NULL);
    }
    // SAFETY: non-null; readable by the caller's contract. `P` is plain data (f64 and u8 only),
    // so any bytes are a valid value.
    let c = unsafe { core::ptr::read(p) };
    c.to_core()
}

/// `*_init`.
///
/// # Safety
/// `s` is null or points to writable storage of the state's size; `p` null or readable.
unsafe fn init<C: FfiController>(s: *mut Slot<C>, p: *const C::P) -> i32 {
    if s.is_null() {
        return UWML_E_NULL;
    }
    // SAFETY: forwarded contract.
    let core = match unsafe { read_params(p) } {
        Ok(c) => c,
        Err(e) => return e,
    };
    let env = Environment::DEPTH_1000M;
    let ctrl = match model(0, env).and_then(|m| C::build(core, m)) {
        Ok(c) => c,
        Err(e) => return e,
    };
    let slot = Slot {
        magic: C::MAGIC,
        steps: 0,
        last_code: UWML_OK,
        terms: 0,
        env,
        out: initial_output(),
        ctrl,
    };
    // SAFETY: non-null, writable, aligned and large enough (compile-time checks below); the old
    // contents need no drop (every field is plain data), so overwriting without reading is fine.
    unsafe { core::ptr::write(s, slot) };
    UWML_OK
}

/// `*_step`.
///
/// # Safety
/// Every pointer is null or valid for its documented length (three `double`); `s` as
/// [`slot_mut`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn step<C: FfiController>(
    s: *mut Slot<C>,
    q: *const f64,
    dq: *const f64,
    q_ref: *const f64,
    dq_ref: *const f64,
    ddq_ref: *const f64,
    tau: *mut f64,
) -> i32 {
    if tau.is_null() {
        return UWML_E_NULL;
    }
    if q.is_null() || dq.is_null() || q_ref.is_null() || dq_ref.is_null() || ddq_ref.is_null() {
        // SAFETY: tau non-null, three writable doubles by contract.
        unsafe { write3(tau, [0.0; 3]) };
        return UWML_E_NULL;
    }
    // SAFETY: forwarded contract.
    let Some(slot) = (unsafe { slot_mut(s) }) else {
        // SAFETY: tau non-null, three writable doubles by contract.
        unsafe { write3(tau, [0.0; 3]) };
        return if s.is_null() {
            UWML_E_NULL
        } else {
            UWML_E_NOT_INITIALISED
        };
    };
    // SAFETY: all five non-null, three readable, f64-aligned doubles each by contract, not
    // written during the call (the caller's inputs); `[f64; 3]` has f64's alignment. The
    // measurement is borrowed in place (no copy), the reference copied into its struct.
    let (qv, dqv, r) = unsafe {
        (
            &*q.cast::<Vec3>(),
            &*dq.cast::<Vec3>(),
            Reference {
                q: read3(q_ref),
                dq: read3(dq_ref),
                ddq: read3(ddq_ref),
            },
        )
    };
    slot.ctrl.step_into(qv, dqv, &r, &mut slot.out);
    slot.steps = slot.steps.wrapping_add(1);
    let code = if slot.out.input_fault {
        UWML_E_INPUT_NOT_FINITE
    } else if !finite3(&slot.out.tau) {
        slot.out.tau = [0.0; 3];
        UWML_E_OUTPUT_NOT_FINITE
    } else {
        UWML_OK
    };
    slot.last_code = code;
    // SAFETY: tau non-null, three writable doubles by contract.
    unsafe { write3(tau, slot.out.tau) };
    code
}

/// `*_reset`.
///
/// # Safety
/// As [`slot_mut`].
unsafe fn reset<C: FfiController>(s: *mut Slot<C>) {
    // SAFETY: forwarded contract.
    if let Some(slot) = unsafe { slot_mut(s) } {
        slot.ctrl.reset();
        slot.out = initial_output();
        slot.last_code = UWML_OK;
    }
}

/// `*_set_params`: bumpless (the controller state is kept), validated first.
///
/// # Safety
/// As [`slot_mut`]; `p` null or readable.
unsafe fn set_params<C: FfiController>(s: *mut Slot<C>, p: *const C::P) -> i32 {
    // SAFETY: forwarded contract.
    let Some(slot) = (unsafe { slot_mut(s) }) else {
        return if s.is_null() {
            UWML_E_NULL
        } else {
            UWML_E_NOT_INITIALISED
        };
    };
    // SAFETY: forwarded contract.
    let core = match unsafe { read_params(p) } {
        Ok(c) => c,
        Err(e) => return e,
    };
    match model(slot.terms, slot.env).and_then(|m| slot.ctrl.rebuild(core, m)) {
        Ok(c) => {
            slot.ctrl = c;
            UWML_OK
        }
        Err(e) => e,
    }
}

/// `*_get_params`.
///
/// # Safety
/// As [`slot_ref`]; `out` null or writable.
unsafe fn get_params<C: FfiController>(s: *const Slot<C>, out: *mut C::P) -> i32 {
    // SAFETY: forwarded contract.
    let Some(slot) = (unsafe { slot_ref(s) }) else {
        return if s.is_null() {
            UWML_E_NULL
        } else {
            UWML_E_NOT_INITIALISED
        };
    };
    // SAFETY: forwarded contract.
    unsafe { preset(out, &slot.ctrl.core_params()) }
}

/// `*_set_underwater`: the nominal model's underwater terms and operating point, kept state.
///
/// # Safety
/// As [`slot_mut`].
unsafe fn set_underwater<C: FfiController>(
    s: *mut Slot<C>,
    terms: u32,
    pressure_mpa: f64,
    temperature_c: f64,
) -> i32 {
    // SAFETY: forwarded contract.
    let Some(slot) = (unsafe { slot_mut(s) }) else {
        return if s.is_null() {
            UWML_E_NULL
        } else {
            UWML_E_NOT_INITIALISED
        };
    };
    let env = Environment {
        pressure_mpa,
        temperature_c,
    };
    let p = slot.ctrl.core_params();
    match model(terms, env).and_then(|m| slot.ctrl.rebuild(p, m)) {
        Ok(c) => {
            slot.ctrl = c;
            slot.terms = terms;
            slot.env = env;
            UWML_OK
        }
        Err(e) => e,
    }
}

/// `*_diagnostics`.
///
/// # Safety
/// As [`slot_ref`]; `out` null or writable.
unsafe fn diagnostics<C: FfiController>(s: *const Slot<C>, out: *mut UwmlDiagnostics) -> i32 {
    if out.is_null() {
        return UWML_E_NULL;
    }
    // SAFETY: forwarded contract.
    let Some(slot) = (unsafe { slot_ref(s) }) else {
        return if s.is_null() {
            UWML_E_NULL
        } else {
            UWML_E_NOT_INITIALISED
        };
    };
    let o = &slot.out;
    let d = UwmlDiagnostics {
        tau: o.tau,
        tau_unlimited: o.tau_unlimited,
        s: o.s,
        x_hat: o.x_hat,
        l_gain: o.l_gain,
        pressure_mpa: slot.env.pressure_mpa,
        temperature_c: slot.env.temperature_c,
        steps: slot.steps,
        last_code: slot.last_code,
        underwater_terms: slot.terms,
        saturated: o.saturated.map(u8::from),
        input_fault: u8::from(o.input_fault),
        _reserved: [0; 4],
    };
    // SAFETY: non-null, writable by contract.
    unsafe { core::ptr::write(out, d) };
    UWML_OK
}

// One module per controller, then the plant helpers. The declaration order is the header's item
// order (cbindgen follows it), hence each `mod` with its re-export rather than sorted groups.
mod astsmc_eso;
pub use astsmc_eso::*;
mod smc_eso;
pub use smc_eso::*;
mod smc;
pub use smc::*;
mod afsmc;
pub use afsmc::*;
mod paper;
pub use paper::*;

/// Size in bytes of the Rust slot of each controller (for the tests and the report).
pub fn slot_sizes() -> [usize; 4] {
    [
        size_of::<Slot<AstSmcEso<Model>>>(),
        size_of::<Slot<SmcEso<Model>>>(),
        size_of::<Slot<Smc<Model>>>(),
        size_of::<Slot<Afsmc<Model>>>(),
    ]
}
