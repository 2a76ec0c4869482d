//! The ASTSMC-ESO controller's `extern "C"` functions (`uwml_astsmc_eso_*`) and its fixed-size state
//! [`UwmlAstSmcEso`]: thin forwards to the generic helpers of [`crate::abi`].

use super::{
    diagnostics, get_params, init, preset, reset, set_params, set_underwater, slot_mut, step,
    Model, Slot, UwmlDiagnostics, UWML_ASTSMC_ESO_WORDS,
};
use crate::params::UwmlAstSmcEsoParams;
use core::mem::{align_of, size_of};
use uwml_core::control::{AstSmcEso, AstSmcEsoParams};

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

/// One control period (docs/discretisation.md): measurement `q` `[rad]`, `dq` `[rad/s]`,
/// reference `q_ref` `[rad]`, `dq_ref` `[rad/s]`, `ddq_ref` `[rad/s^2]` in, torque `tau` `[N.m]`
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
/// and set their operating point: ambient pressure `[MPa]` in `[0, 120]` (10.1 ~ 1000 m)
/// and oil temperature `[degC]` in `[-5, 80]` (docs/disturbances.md). The controller state is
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

/// Rust-side access to the core controller inside an initialised state, so tests and benchmarks
/// can place it in a chosen state (e.g. an adaptive gain at its floor) before stepping it
/// through the ABI. Not part of the C ABI. `None` if `c` was not initialised by its `init`.
pub fn astsmc_eso_controller(c: &mut UwmlAstSmcEso) -> Option<&mut AstSmcEso<Model>> {
    // SAFETY: `c` is a valid, exclusive reference to a state of this controller's size.
    unsafe { slot_mut::<AstSmcEso<Model>>((c as *mut UwmlAstSmcEso).cast()) }.map(|s| &mut s.ctrl)
}
