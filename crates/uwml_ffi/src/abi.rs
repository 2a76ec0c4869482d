//! The `extern "C"` functions and the fixed-size controller states.
//!
//! Each controller's state (`UwmlAstSmcEso`, ...) is a plain array of `uint64_t` words that
//! holds a [`Slot`]: a magic word (which controller, which ABI major version), the core's
//! controller with its nominal model, and the last step's output (the diagnostics). Its size is
//! fixed per ABI major version, with headroom, and checked at compile time against the Rust type.
//!
//! Calling rules (docs/plc.md): `*_init` before anything else; then `*_step` once per cycle. All
//! functions run in bounded time, never allocate, never block and never panic; the state is not
//! shared between threads by the library (one state per task; calls on one state must not run
//! concurrently).

use crate::codes::*;
use crate::params::*;
use core::mem::{align_of, size_of};
use uwml_core::control::{
    Afsmc, AfsmcParams, AstSmcEso, AstSmcEsoParams, ControlOutput, Controller, Reference, Smc,
    SmcEso, SmcEsoParams, SmcParams,
};
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_core::math::{Mat3, Vec3};
use uwml_core::traj::Gait;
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
    /// Torque command after the limit [N.m] (what the last step wrote).
    pub tau: [f64; 3],
    /// Torque before the limit [N.m].
    pub tau_unlimited: [f64; 3],
    /// Sliding variable `s = e2 + lambda1 e1` (15) [rad/s].
    pub s: [f64; 3],
    /// Observer state after its update, rows `x_hat1` [rad], `x_hat2` [rad/s], `x_hat3` [rad/s^2].
    pub x_hat: [[f64; 3]; 3],
    /// Adaptive function `L = max(l0 + l, epsilon)` (32) [1].
    pub l_gain: [f64; 3],
    /// Operating point of the underwater terms: pressure [MPa].
    pub pressure_mpa: f64,
    /// Operating point of the underwater terms: oil temperature [degC].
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

// ---- ASTSMC-ESO ----

/// The ASTSMC-ESO controller state: a complete type of fixed size the caller declares (a static
/// is fine). Opaque: only the `uwml_astsmc_eso_*` functions touch it; `uwml_astsmc_eso_init` must run
/// before any other call on it (a zeroed state reports `UWML_E_NOT_INITIALISED`).
#[repr(C)]
pub struct UwmlAstSmcEso {
    /// Private storage (a zeroed state is "not initialised").
    pub _opaque: [u64; UWML_ASTSMC_ESO_WORDS],
}

const _: () = assert!(size_of::<Slot<AstSmcEso<Model>>>() <= size_of::<UwmlAstSmcEso>());
const _: () = assert!(align_of::<Slot<AstSmcEso<Model>>>() <= align_of::<UwmlAstSmcEso>());
const _: () = assert!(align_of::<Slot<AstSmcEso<Model>>>() <= 8);

/// Fill `out` with the Table 3 parameters (the paper's simulation, Section 5; measured observer initialisation, no delay, no limit).
/// 0 or `UWML_E_NULL`.
///
/// # Safety
/// `out` is null or points to a writable parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_astsmc_eso_params_table3(out: *mut UwmlAstSmcEsoParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { preset(out, &AstSmcEsoParams::table3()) }
}

/// Fill `out` with the Table 6 parameters (the paper's experiment, Section 6).
/// 0 or `UWML_E_NULL`.
///
/// # Safety
/// `out` is null or points to a writable parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_astsmc_eso_params_table6(out: *mut UwmlAstSmcEsoParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { preset(out, &AstSmcEsoParams::table6()) }
}

/// Validate `p` and initialise `c` with the rigid nominal model of the paper leg (no
/// underwater terms: the paper-sim controller). Returns 0, `UWML_E_NULL`,
/// `UWML_E_OBSERVER_INIT` or the `UWML_E_PARAM_*` code of the first invalid field; on
/// error `c` is left as it was.
///
/// # Safety
/// `c` is null or points to a writable state; `p` is null or points to a readable
/// parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_astsmc_eso_init(
    c: *mut UwmlAstSmcEso,
    p: *const UwmlAstSmcEsoParams,
) -> i32 {
    // SAFETY: forwarded contract; the state is large and aligned enough for the slot
    // (compile-time checks above).
    unsafe { init::<AstSmcEso<Model>>(c.cast(), p) }
}

/// One control period (docs/discretisation.md): measurement `q` [rad], `dq` [rad/s],
/// reference `q_ref` [rad], `dq_ref` [rad/s], `ddq_ref` [rad/s^2] in, torque `tau` [N.m]
/// out -- each three `double`, joint order hip yaw, hip pitch, knee pitch. Returns 0,
/// `UWML_E_NULL`, `UWML_E_NOT_INITIALISED`, `UWML_E_INPUT_NOT_FINITE` or
/// `UWML_E_OUTPUT_NOT_FINITE`; `tau` (when not null) is always written and always finite
/// (zero on every error).
///
/// # Safety
/// Each pointer is null or points to three `double` (readable, `tau` writable); `c` is
/// null or a state of this controller not used concurrently.
#[no_mangle]
pub unsafe extern "C" fn uwml_astsmc_eso_step(
    c: *mut UwmlAstSmcEso,
    q: *const f64,
    dq: *const f64,
    q_ref: *const f64,
    dq_ref: *const f64,
    ddq_ref: *const f64,
    tau: *mut f64,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { step::<AstSmcEso<Model>>(c.cast(), q, dq, q_ref, dq_ref, ddq_ref, tau) }
}

/// Back to the initial controller state (the next step initialises the observer again);
/// parameters and underwater terms are kept. Does nothing on a null or uninitialised
/// state.
///
/// # Safety
/// `c` is null or points to a state of this controller.
#[no_mangle]
pub unsafe extern "C" fn uwml_astsmc_eso_reset(c: *mut UwmlAstSmcEso) {
    // SAFETY: forwarded contract.
    unsafe { reset::<AstSmcEso<Model>>(c.cast()) }
}

/// Replace the parameters bumplessly: the controller state (observer, integrators,
/// adaptive gains) is kept, the next step uses the new gains. Call between two steps
/// (at a cycle boundary). Validated first; on error nothing changes. Returns as `uwml_astsmc_eso_init`,
/// or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// As `uwml_astsmc_eso_init`, on an initialised state.
#[no_mangle]
pub unsafe extern "C" fn uwml_astsmc_eso_set_params(
    c: *mut UwmlAstSmcEso,
    p: *const UwmlAstSmcEsoParams,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { set_params::<AstSmcEso<Model>>(c.cast(), p) }
}

/// Copy the parameters in use into `out`. 0, `UWML_E_NULL` or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// `c` null or a state of this controller; `out` null or writable.
#[no_mangle]
pub unsafe extern "C" fn uwml_astsmc_eso_get_params(
    c: *const UwmlAstSmcEso,
    out: *mut UwmlAstSmcEsoParams,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { get_params::<AstSmcEso<Model>>(c.cast(), out) }
}

/// Switch the nominal model's underwater terms (`UWML_TERM_*` bits, 0 = rigid only)
/// and set their operating point: ambient pressure [MPa] in [0, 120] (10.1 ~ 1000 m)
/// and oil temperature [degC] in [-5, 80] (docs/disturbances.md). The controller state is
/// kept. Returns 0, `UWML_E_NULL`, `UWML_E_NOT_INITIALISED`, `UWML_E_TERMS`,
/// `UWML_E_PRESSURE` or `UWML_E_TEMPERATURE`; on error nothing changes. Not real-time
/// critical but bounded (a few us): call it between steps when depth or temperature
/// changed.
///
/// # Safety
/// `c` null or a state of this controller.
#[no_mangle]
pub unsafe extern "C" fn uwml_astsmc_eso_set_underwater(
    c: *mut UwmlAstSmcEso,
    terms: u32,
    pressure_mpa: f64,
    temperature_c: f64,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { set_underwater::<AstSmcEso<Model>>(c.cast(), terms, pressure_mpa, temperature_c) }
}

/// The last step's diagnostics (sliding variable, observer state, adaptive gain, limit
/// flags, step count, last code). 0, `UWML_E_NULL` or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// `c` null or a state of this controller; `out` null or writable.
#[no_mangle]
pub unsafe extern "C" fn uwml_astsmc_eso_diagnostics(
    c: *const UwmlAstSmcEso,
    out: *mut UwmlDiagnostics,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { diagnostics::<AstSmcEso<Model>>(c.cast(), out) }
}

// ---- SMC-ESO ----

/// The SMC-ESO controller state: a complete type of fixed size the caller declares (a static
/// is fine). Opaque: only the `uwml_smc_eso_*` functions touch it; `uwml_smc_eso_init` must run
/// before any other call on it (a zeroed state reports `UWML_E_NOT_INITIALISED`).
#[repr(C)]
pub struct UwmlSmcEso {
    /// Private storage (a zeroed state is "not initialised").
    pub _opaque: [u64; UWML_SMC_ESO_WORDS],
}

const _: () = assert!(size_of::<Slot<SmcEso<Model>>>() <= size_of::<UwmlSmcEso>());
const _: () = assert!(align_of::<Slot<SmcEso<Model>>>() <= align_of::<UwmlSmcEso>());
const _: () = assert!(align_of::<Slot<SmcEso<Model>>>() <= 8);

/// Fill `out` with the gains the paper's simulation uses for this baseline (the paper prints no Table 3 for it; the paper-sim scenario uses its Table 6 gains, docs/scenarios.md).
/// 0 or `UWML_E_NULL`.
///
/// # Safety
/// `out` is null or points to a writable parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_eso_params_table3(out: *mut UwmlSmcEsoParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { preset(out, &SmcEsoParams::table6()) }
}

/// Fill `out` with the Table 6 parameters (the paper's experiment, Section 6).
/// 0 or `UWML_E_NULL`.
///
/// # Safety
/// `out` is null or points to a writable parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_eso_params_table6(out: *mut UwmlSmcEsoParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { preset(out, &SmcEsoParams::table6()) }
}

/// Validate `p` and initialise `c` with the rigid nominal model of the paper leg (no
/// underwater terms: the paper-sim controller). Returns 0, `UWML_E_NULL`,
/// `UWML_E_OBSERVER_INIT` or the `UWML_E_PARAM_*` code of the first invalid field; on
/// error `c` is left as it was.
///
/// # Safety
/// `c` is null or points to a writable state; `p` is null or points to a readable
/// parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_eso_init(c: *mut UwmlSmcEso, p: *const UwmlSmcEsoParams) -> i32 {
    // SAFETY: forwarded contract; the state is large and aligned enough for the slot
    // (compile-time checks above).
    unsafe { init::<SmcEso<Model>>(c.cast(), p) }
}

/// One control period (docs/discretisation.md): measurement `q` [rad], `dq` [rad/s],
/// reference `q_ref` [rad], `dq_ref` [rad/s], `ddq_ref` [rad/s^2] in, torque `tau` [N.m]
/// out -- each three `double`, joint order hip yaw, hip pitch, knee pitch. Returns 0,
/// `UWML_E_NULL`, `UWML_E_NOT_INITIALISED`, `UWML_E_INPUT_NOT_FINITE` or
/// `UWML_E_OUTPUT_NOT_FINITE`; `tau` (when not null) is always written and always finite
/// (zero on every error).
///
/// # Safety
/// Each pointer is null or points to three `double` (readable, `tau` writable); `c` is
/// null or a state of this controller not used concurrently.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_eso_step(
    c: *mut UwmlSmcEso,
    q: *const f64,
    dq: *const f64,
    q_ref: *const f64,
    dq_ref: *const f64,
    ddq_ref: *const f64,
    tau: *mut f64,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { step::<SmcEso<Model>>(c.cast(), q, dq, q_ref, dq_ref, ddq_ref, tau) }
}

/// Back to the initial controller state (the next step initialises the observer again);
/// parameters and underwater terms are kept. Does nothing on a null or uninitialised
/// state.
///
/// # Safety
/// `c` is null or points to a state of this controller.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_eso_reset(c: *mut UwmlSmcEso) {
    // SAFETY: forwarded contract.
    unsafe { reset::<SmcEso<Model>>(c.cast()) }
}

/// Replace the parameters bumplessly: the controller state (observer, integrators,
/// adaptive gains) is kept, the next step uses the new gains. Call between two steps
/// (at a cycle boundary). Validated first; on error nothing changes. Returns as `uwml_smc_eso_init`,
/// or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// As `uwml_smc_eso_init`, on an initialised state.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_eso_set_params(
    c: *mut UwmlSmcEso,
    p: *const UwmlSmcEsoParams,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { set_params::<SmcEso<Model>>(c.cast(), p) }
}

/// Copy the parameters in use into `out`. 0, `UWML_E_NULL` or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// `c` null or a state of this controller; `out` null or writable.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_eso_get_params(
    c: *const UwmlSmcEso,
    out: *mut UwmlSmcEsoParams,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { get_params::<SmcEso<Model>>(c.cast(), out) }
}

/// Switch the nominal model's underwater terms (`UWML_TERM_*` bits, 0 = rigid only)
/// and set their operating point: ambient pressure [MPa] in [0, 120] (10.1 ~ 1000 m)
/// and oil temperature [degC] in [-5, 80] (docs/disturbances.md). The controller state is
/// kept. Returns 0, `UWML_E_NULL`, `UWML_E_NOT_INITIALISED`, `UWML_E_TERMS`,
/// `UWML_E_PRESSURE` or `UWML_E_TEMPERATURE`; on error nothing changes. Not real-time
/// critical but bounded (a few us): call it between steps when depth or temperature
/// changed.
///
/// # Safety
/// `c` null or a state of this controller.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_eso_set_underwater(
    c: *mut UwmlSmcEso,
    terms: u32,
    pressure_mpa: f64,
    temperature_c: f64,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { set_underwater::<SmcEso<Model>>(c.cast(), terms, pressure_mpa, temperature_c) }
}

/// The last step's diagnostics (sliding variable, observer state, adaptive gain, limit
/// flags, step count, last code). 0, `UWML_E_NULL` or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// `c` null or a state of this controller; `out` null or writable.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_eso_diagnostics(
    c: *const UwmlSmcEso,
    out: *mut UwmlDiagnostics,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { diagnostics::<SmcEso<Model>>(c.cast(), out) }
}

// ---- SMC ----

/// The SMC controller state: a complete type of fixed size the caller declares (a static
/// is fine). Opaque: only the `uwml_smc_*` functions touch it; `uwml_smc_init` must run
/// before any other call on it (a zeroed state reports `UWML_E_NOT_INITIALISED`).
#[repr(C)]
pub struct UwmlSmc {
    /// Private storage (a zeroed state is "not initialised").
    pub _opaque: [u64; UWML_SMC_WORDS],
}

const _: () = assert!(size_of::<Slot<Smc<Model>>>() <= size_of::<UwmlSmc>());
const _: () = assert!(align_of::<Slot<Smc<Model>>>() <= align_of::<UwmlSmc>());
const _: () = assert!(align_of::<Slot<Smc<Model>>>() <= 8);

/// Fill `out` with the gains the paper's simulation uses for this baseline (the paper prints no Table 3 for it; the paper-sim scenario uses its Table 6 gains, docs/scenarios.md).
/// 0 or `UWML_E_NULL`.
///
/// # Safety
/// `out` is null or points to a writable parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_params_table3(out: *mut UwmlSmcParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { preset(out, &SmcParams::table6()) }
}

/// Fill `out` with the Table 6 parameters (the paper's experiment, Section 6).
/// 0 or `UWML_E_NULL`.
///
/// # Safety
/// `out` is null or points to a writable parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_params_table6(out: *mut UwmlSmcParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { preset(out, &SmcParams::table6()) }
}

/// Validate `p` and initialise `c` with the rigid nominal model of the paper leg (no
/// underwater terms: the paper-sim controller). Returns 0, `UWML_E_NULL`,
/// `UWML_E_OBSERVER_INIT` or the `UWML_E_PARAM_*` code of the first invalid field; on
/// error `c` is left as it was.
///
/// # Safety
/// `c` is null or points to a writable state; `p` is null or points to a readable
/// parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_init(c: *mut UwmlSmc, p: *const UwmlSmcParams) -> i32 {
    // SAFETY: forwarded contract; the state is large and aligned enough for the slot
    // (compile-time checks above).
    unsafe { init::<Smc<Model>>(c.cast(), p) }
}

/// One control period (docs/discretisation.md): measurement `q` [rad], `dq` [rad/s],
/// reference `q_ref` [rad], `dq_ref` [rad/s], `ddq_ref` [rad/s^2] in, torque `tau` [N.m]
/// out -- each three `double`, joint order hip yaw, hip pitch, knee pitch. Returns 0,
/// `UWML_E_NULL`, `UWML_E_NOT_INITIALISED`, `UWML_E_INPUT_NOT_FINITE` or
/// `UWML_E_OUTPUT_NOT_FINITE`; `tau` (when not null) is always written and always finite
/// (zero on every error).
///
/// # Safety
/// Each pointer is null or points to three `double` (readable, `tau` writable); `c` is
/// null or a state of this controller not used concurrently.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_step(
    c: *mut UwmlSmc,
    q: *const f64,
    dq: *const f64,
    q_ref: *const f64,
    dq_ref: *const f64,
    ddq_ref: *const f64,
    tau: *mut f64,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { step::<Smc<Model>>(c.cast(), q, dq, q_ref, dq_ref, ddq_ref, tau) }
}

/// Back to the initial controller state (the next step initialises the observer again);
/// parameters and underwater terms are kept. Does nothing on a null or uninitialised
/// state.
///
/// # Safety
/// `c` is null or points to a state of this controller.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_reset(c: *mut UwmlSmc) {
    // SAFETY: forwarded contract.
    unsafe { reset::<Smc<Model>>(c.cast()) }
}

/// Replace the parameters bumplessly: the controller state (observer, integrators,
/// adaptive gains) is kept, the next step uses the new gains. Call between two steps
/// (at a cycle boundary). Validated first; on error nothing changes. Returns as `uwml_smc_init`,
/// or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// As `uwml_smc_init`, on an initialised state.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_set_params(c: *mut UwmlSmc, p: *const UwmlSmcParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { set_params::<Smc<Model>>(c.cast(), p) }
}

/// Copy the parameters in use into `out`. 0, `UWML_E_NULL` or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// `c` null or a state of this controller; `out` null or writable.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_get_params(c: *const UwmlSmc, out: *mut UwmlSmcParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { get_params::<Smc<Model>>(c.cast(), out) }
}

/// Switch the nominal model's underwater terms (`UWML_TERM_*` bits, 0 = rigid only)
/// and set their operating point: ambient pressure [MPa] in [0, 120] (10.1 ~ 1000 m)
/// and oil temperature [degC] in [-5, 80] (docs/disturbances.md). The controller state is
/// kept. Returns 0, `UWML_E_NULL`, `UWML_E_NOT_INITIALISED`, `UWML_E_TERMS`,
/// `UWML_E_PRESSURE` or `UWML_E_TEMPERATURE`; on error nothing changes. Not real-time
/// critical but bounded (a few us): call it between steps when depth or temperature
/// changed.
///
/// # Safety
/// `c` null or a state of this controller.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_set_underwater(
    c: *mut UwmlSmc,
    terms: u32,
    pressure_mpa: f64,
    temperature_c: f64,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { set_underwater::<Smc<Model>>(c.cast(), terms, pressure_mpa, temperature_c) }
}

/// The last step's diagnostics (sliding variable, observer state, adaptive gain, limit
/// flags, step count, last code). 0, `UWML_E_NULL` or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// `c` null or a state of this controller; `out` null or writable.
#[no_mangle]
pub unsafe extern "C" fn uwml_smc_diagnostics(c: *const UwmlSmc, out: *mut UwmlDiagnostics) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { diagnostics::<Smc<Model>>(c.cast(), out) }
}

// ---- AFSMC ----

/// The AFSMC controller state: a complete type of fixed size the caller declares (a static
/// is fine). Opaque: only the `uwml_afsmc_*` functions touch it; `uwml_afsmc_init` must run
/// before any other call on it (a zeroed state reports `UWML_E_NOT_INITIALISED`).
#[repr(C)]
pub struct UwmlAfsmc {
    /// Private storage (a zeroed state is "not initialised").
    pub _opaque: [u64; UWML_AFSMC_WORDS],
}

const _: () = assert!(size_of::<Slot<Afsmc<Model>>>() <= size_of::<UwmlAfsmc>());
const _: () = assert!(align_of::<Slot<Afsmc<Model>>>() <= align_of::<UwmlAfsmc>());
const _: () = assert!(align_of::<Slot<Afsmc<Model>>>() <= 8);

/// Fill `out` with the gains the paper's simulation uses for this baseline (the paper prints no Table 3 for it; the paper-sim scenario uses its Table 6 gains, docs/scenarios.md).
/// 0 or `UWML_E_NULL`.
///
/// # Safety
/// `out` is null or points to a writable parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_afsmc_params_table3(out: *mut UwmlAfsmcParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { preset(out, &AfsmcParams::table6()) }
}

/// Fill `out` with the Table 6 parameters (the paper's experiment, Section 6).
/// 0 or `UWML_E_NULL`.
///
/// # Safety
/// `out` is null or points to a writable parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_afsmc_params_table6(out: *mut UwmlAfsmcParams) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { preset(out, &AfsmcParams::table6()) }
}

/// Validate `p` and initialise `c` with the rigid nominal model of the paper leg (no
/// underwater terms: the paper-sim controller). Returns 0, `UWML_E_NULL`,
/// `UWML_E_OBSERVER_INIT` or the `UWML_E_PARAM_*` code of the first invalid field; on
/// error `c` is left as it was.
///
/// # Safety
/// `c` is null or points to a writable state; `p` is null or points to a readable
/// parameter struct.
#[no_mangle]
pub unsafe extern "C" fn uwml_afsmc_init(c: *mut UwmlAfsmc, p: *const UwmlAfsmcParams) -> i32 {
    // SAFETY: forwarded contract; the state is large and aligned enough for the slot
    // (compile-time checks above).
    unsafe { init::<Afsmc<Model>>(c.cast(), p) }
}

/// One control period (docs/discretisation.md): measurement `q` [rad], `dq` [rad/s],
/// reference `q_ref` [rad], `dq_ref` [rad/s], `ddq_ref` [rad/s^2] in, torque `tau` [N.m]
/// out -- each three `double`, joint order hip yaw, hip pitch, knee pitch. Returns 0,
/// `UWML_E_NULL`, `UWML_E_NOT_INITIALISED`, `UWML_E_INPUT_NOT_FINITE` or
/// `UWML_E_OUTPUT_NOT_FINITE`; `tau` (when not null) is always written and always finite
/// (zero on every error).
///
/// # Safety
/// Each pointer is null or points to three `double` (readable, `tau` writable); `c` is
/// null or a state of this controller not used concurrently.
#[no_mangle]
pub unsafe extern "C" fn uwml_afsmc_step(
    c: *mut UwmlAfsmc,
    q: *const f64,
    dq: *const f64,
    q_ref: *const f64,
    dq_ref: *const f64,
    ddq_ref: *const f64,
    tau: *mut f64,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { step::<Afsmc<Model>>(c.cast(), q, dq, q_ref, dq_ref, ddq_ref, tau) }
}

/// Back to the initial controller state (the next step initialises the observer again);
/// parameters and underwater terms are kept. Does nothing on a null or uninitialised
/// state.
///
/// # Safety
/// `c` is null or points to a state of this controller.
#[no_mangle]
pub unsafe extern "C" fn uwml_afsmc_reset(c: *mut UwmlAfsmc) {
    // SAFETY: forwarded contract.
    unsafe { reset::<Afsmc<Model>>(c.cast()) }
}

/// Replace the parameters bumplessly: the controller state (observer, integrators,
/// adaptive gains) is kept, the next step uses the new gains. Call between two steps
/// (at a cycle boundary). Validated first; on error nothing changes. Returns as `uwml_afsmc_init`,
/// or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// As `uwml_afsmc_init`, on an initialised state.
#[no_mangle]
pub unsafe extern "C" fn uwml_afsmc_set_params(
    c: *mut UwmlAfsmc,
    p: *const UwmlAfsmcParams,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { set_params::<Afsmc<Model>>(c.cast(), p) }
}

/// Copy the parameters in use into `out`. 0, `UWML_E_NULL` or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// `c` null or a state of this controller; `out` null or writable.
#[no_mangle]
pub unsafe extern "C" fn uwml_afsmc_get_params(
    c: *const UwmlAfsmc,
    out: *mut UwmlAfsmcParams,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { get_params::<Afsmc<Model>>(c.cast(), out) }
}

/// Switch the nominal model's underwater terms (`UWML_TERM_*` bits, 0 = rigid only)
/// and set their operating point: ambient pressure [MPa] in [0, 120] (10.1 ~ 1000 m)
/// and oil temperature [degC] in [-5, 80] (docs/disturbances.md). The controller state is
/// kept. Returns 0, `UWML_E_NULL`, `UWML_E_NOT_INITIALISED`, `UWML_E_TERMS`,
/// `UWML_E_PRESSURE` or `UWML_E_TEMPERATURE`; on error nothing changes. Not real-time
/// critical but bounded (a few us): call it between steps when depth or temperature
/// changed.
///
/// # Safety
/// `c` null or a state of this controller.
#[no_mangle]
pub unsafe extern "C" fn uwml_afsmc_set_underwater(
    c: *mut UwmlAfsmc,
    terms: u32,
    pressure_mpa: f64,
    temperature_c: f64,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { set_underwater::<Afsmc<Model>>(c.cast(), terms, pressure_mpa, temperature_c) }
}

/// The last step's diagnostics (sliding variable, observer state, adaptive gain, limit
/// flags, step count, last code). 0, `UWML_E_NULL` or `UWML_E_NOT_INITIALISED`.
///
/// # Safety
/// `c` null or a state of this controller; `out` null or writable.
#[no_mangle]
pub unsafe extern "C" fn uwml_afsmc_diagnostics(
    c: *const UwmlAfsmc,
    out: *mut UwmlDiagnostics,
) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { diagnostics::<Afsmc<Model>>(c.cast(), out) }
}

/// Rust-side access to the core controller inside an initialised state, so tests and benchmarks
/// can place it in a chosen state (e.g. an adaptive gain at its floor) before stepping it
/// through the ABI. Not part of the C ABI. `None` if `c` was not initialised by its `init`.
pub fn astsmc_eso_controller(c: &mut UwmlAstSmcEso) -> Option<&mut AstSmcEso<Model>> {
    // SAFETY: `c` is a valid, exclusive reference to a state of this controller's size.
    unsafe { slot_mut::<AstSmcEso<Model>>((c as *mut UwmlAstSmcEso).cast()) }.map(|s| &mut s.ctrl)
}

/// As [`astsmc_eso_controller`], for SMC-ESO.
pub fn smc_eso_controller(c: &mut UwmlSmcEso) -> Option<&mut SmcEso<Model>> {
    // SAFETY: as in `astsmc_eso_controller`.
    unsafe { slot_mut::<SmcEso<Model>>((c as *mut UwmlSmcEso).cast()) }.map(|s| &mut s.ctrl)
}

/// As [`astsmc_eso_controller`], for SMC.
pub fn smc_controller(c: &mut UwmlSmc) -> Option<&mut Smc<Model>> {
    // SAFETY: as in `astsmc_eso_controller`.
    unsafe { slot_mut::<Smc<Model>>((c as *mut UwmlSmc).cast()) }.map(|s| &mut s.ctrl)
}

/// As [`astsmc_eso_controller`], for AFSMC.
pub fn afsmc_controller(c: &mut UwmlAfsmc) -> Option<&mut Afsmc<Model>> {
    // SAFETY: as in `astsmc_eso_controller`.
    unsafe { slot_mut::<Afsmc<Model>>((c as *mut UwmlAfsmc).cast()) }.map(|s| &mut s.ctrl)
}

/// Size in bytes of the Rust slot of each controller (for the tests and the report).
pub fn slot_sizes() -> [usize; 4] {
    [
        size_of::<Slot<AstSmcEso<Model>>>(),
        size_of::<Slot<SmcEso<Model>>>(),
        size_of::<Slot<Smc<Model>>>(),
        size_of::<Slot<Afsmc<Model>>>(),
    ]
}

/// The paper's reference gait at `t` [s] (eq. 37 through the inverse kinematics,
/// docs/scenarios.md): `q` [rad], `dq` [rad/s], `ddq` [rad/s^2], three `double` each. Returns 0,
/// `UWML_E_NULL`, or `UWML_E_INPUT_NOT_FINITE` when `t` is not finite or the path leaves the
/// inverse kinematics' branch (never for a finite `t`); outputs untouched on error.
///
/// # Safety
/// Each pointer is null or points to three writable `double`.
#[no_mangle]
pub unsafe extern "C" fn uwml_paper_reference(
    t: f64,
    q: *mut f64,
    dq: *mut f64,
    ddq: *mut f64,
) -> i32 {
    if q.is_null() || dq.is_null() || ddq.is_null() {
        return UWML_E_NULL;
    }
    if !t.is_finite() {
        return UWML_E_INPUT_NOT_FINITE;
    }
    match Gait::paper().joint_ref(t) {
        Ok(r) => {
            // SAFETY: non-null, three writable doubles each by contract.
            unsafe {
                write3(q, r.q);
                write3(dq, r.dq);
                write3(ddq, r.ddq);
            }
            UWML_OK
        }
        Err(_) => UWML_E_INPUT_NOT_FINITE,
    }
}

/// The paper leg's rigid dynamics (Table 2, eq. 3 without disturbances): inertia `m` (nine
/// `double`, row-major) [kg.m^2] and bias `C(q, dq/dt) dq/dt + G(q)` [N.m] at `q` [rad], `dq` [rad/s] --
/// what a C test plant integrates. Returns 0, `UWML_E_NULL` or `UWML_E_INPUT_NOT_FINITE`.
///
/// # Safety
/// `q`, `dq` null or three readable `double`; `m` null or nine, `bias` null or three writable.
#[no_mangle]
pub unsafe extern "C" fn uwml_leg_rigid_dynamics(
    q: *const f64,
    dq: *const f64,
    m: *mut f64,
    bias: *mut f64,
) -> i32 {
    if q.is_null() || dq.is_null() || m.is_null() || bias.is_null() {
        return UWML_E_NULL;
    }
    // SAFETY: non-null, three readable doubles each by contract.
    let (qv, dqv) = unsafe { (read3(q), read3(dq)) };
    if !(finite3(&qv) && finite3(&dqv)) {
        return UWML_E_INPUT_NOT_FINITE;
    }
    let leg = RigidLeg::new(LegParams::paper());
    let t = leg.rigid_body_terms(&qv, &dqv);
    let b = uwml_core::math::add(&t.c_dq, &t.g);
    // SAFETY: non-null; nine (m, as [[f64; 3]; 3], f64-aligned) and three writable doubles.
    unsafe {
        core::ptr::write(m.cast::<[[f64; 3]; 3]>(), t.m);
        write3(bias, b);
    }
    UWML_OK
}
