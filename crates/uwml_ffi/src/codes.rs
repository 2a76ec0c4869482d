//! Return codes of the ABI, the ABI version and the small enumerations (observer
//! initialisation, underwater terms). Every function returning `int32_t` returns [`UWML_OK`] or
//! one of the `UWML_E_*` codes below; codes are positive so they fit a PLC's `ErrorID : UDINT`.

use core::ffi::c_char;

/// ABI major version: changes when a struct layout, a state size or a signature changes
/// incompatibly. A host checks `uwml_abi_version() >> 16 == UWML_ABI_VERSION_MAJOR`.
pub const UWML_ABI_VERSION_MAJOR: u32 = 1;
/// ABI minor version: additions only (new functions, new error codes).
pub const UWML_ABI_VERSION_MINOR: u32 = 0;
/// `(major << 16) | minor`, what [`uwml_abi_version`] returns.
pub const UWML_ABI_VERSION: u32 = (UWML_ABI_VERSION_MAJOR << 16) | UWML_ABI_VERSION_MINOR;

/// `observer_init`: initialise the observer as `x_hat = (q, dq/dt, 0)` from the first measurement
/// (hardware; docs/discretisation.md).
pub const UWML_OBSERVER_INIT_MEASURED: u8 = 0;
/// `observer_init`: initialise the observer as `x_hat = 0` (the paper's simulation, Section 5.1).
pub const UWML_OBSERVER_INIT_ZERO: u8 = 1;

/// Underwater term bit: Morison drag of links 2-3 (part of tauw, eq. 3; docs/disturbances.md).
pub const UWML_TERM_DRAG: u32 = 1;
/// Underwater term bit: buoyancy of links 2-3 (part of tauw).
pub const UWML_TERM_BUOYANCY: u32 = 2;
/// Underwater term bit: added mass MA(q) in the nominal inertia Mn.
pub const UWML_TERM_ADDED_MASS: u32 = 4;
/// Underwater term bit: dynamic seal resistance tauf.
pub const UWML_TERM_SEAL: u32 = 8;
/// Underwater term bit: compensation-oil viscous resistance taus.
pub const UWML_TERM_OIL: u32 = 16;
/// Every underwater term (what the `paper-sim-uw` scenario's controller compensates).
pub const UWML_TERMS_ALL: u32 = 31;

/// Success.
pub const UWML_OK: i32 = 0;
/// A pointer argument was null; nothing was read or written.
pub const UWML_E_NULL: i32 = 1;
/// The state was not initialised by `*_init` (e.g. a zeroed static) or belongs to another
/// controller type; nothing was read or written except a zero torque.
pub const UWML_E_NOT_INITIALISED: i32 = 2;
/// A measurement or reference was NaN, infinite or outside the controllers' input bounds
/// (docs/control.md, "Input bounds": e.g. a rate beyond 1000 rad/s): the torque is zero and no
/// state moved.
pub const UWML_E_INPUT_NOT_FINITE: i32 = 3;
/// The control law produced a non-finite torque from finite inputs (inputs far outside the
/// leg's range, e.g. 1e300 rad/s): the torque written is zero; call `*_reset` before resuming.
pub const UWML_E_OUTPUT_NOT_FINITE: i32 = 4;
/// `observer_init` is neither `UWML_OBSERVER_INIT_MEASURED` nor `UWML_OBSERVER_INIT_ZERO`.
pub const UWML_E_OBSERVER_INIT: i32 = 5;
/// The underwater term mask has bits outside `UWML_TERMS_ALL`.
pub const UWML_E_TERMS: i32 = 6;
/// Pressure outside `[0, 120]` MPa (or not finite).
pub const UWML_E_PRESSURE: i32 = 7;
/// Oil temperature outside `[-5, 80]` degC (or not finite).
pub const UWML_E_TEMPERATURE: i32 = 8;
/// The measured task cycle time differs from the controller period `h` by more than the
/// tolerance (reported by the IEC 61131-3 block `FB_UwmlAstSmcEso`, never by the C functions).
pub const UWML_E_CYCLE_TIME: i32 = 9;
/// An internal consistency check failed (a bug: please report it).
pub const UWML_E_INTERNAL: i32 = 10;
/// The library's ABI major version differs from the header's (reported by the IEC 61131-3
/// block, which checks `uwml_abi_version()` at enable).
pub const UWML_E_ABI_VERSION: i32 = 11;

/// `h` outside (0, 1] s.
pub const UWML_E_PARAM_H: i32 = 100;
/// `omega0` not finite and > 0 `[rad/s]`.
pub const UWML_E_PARAM_OMEGA0: i32 = 101;
/// `delay_periods` not 0 or 1.
pub const UWML_E_PARAM_DELAY_PERIODS: i32 = 102;
/// `tau_max`: a joint's limit is not > 0 (NaN, zero, negative or -inf); +inf means no limit.
pub const UWML_E_PARAM_TAU_MAX: i32 = 103;
/// `lambda1` not finite and > 0 `[1/s]` on some joint.
pub const UWML_E_PARAM_LAMBDA1: i32 = 104;
/// `k10` not finite and > 0 `[1/s]`.
pub const UWML_E_PARAM_K10: i32 = 105;
/// `k20` not finite and > 0 `[1/s^2]`.
pub const UWML_E_PARAM_K20: i32 = 106;
/// `alpha0` not finite and > 0.
pub const UWML_E_PARAM_ALPHA0: i32 = 107;
/// `beta0` not finite and > 0 `[rad/s^3]`.
pub const UWML_E_PARAM_BETA0: i32 = 108;
/// `t_lp` not finite and > 0 `[s]`.
pub const UWML_E_PARAM_T_LP: i32 = 109;
/// `a` not finite and > 0 `[1]`.
pub const UWML_E_PARAM_A: i32 = 110;
/// `l0` not finite and > 0 `[1]`.
pub const UWML_E_PARAM_L0: i32 = 111;
/// `rho0` not finite and > 0 `[1/s]`.
pub const UWML_E_PARAM_RHO0: i32 = 112;
/// `gamma` not finite and > 0.
pub const UWML_E_PARAM_GAMMA: i32 = 113;
/// `delta0` not finite and >= 0 `[1]`.
pub const UWML_E_PARAM_DELTA0: i32 = 114;
/// `epsilon` not finite and > 0 `[1]`.
pub const UWML_E_PARAM_EPSILON: i32 = 115;
/// `lambda2` not finite and > 0.
pub const UWML_E_PARAM_LAMBDA2: i32 = 116;
/// `lambda_r` not finite and > 0.
pub const UWML_E_PARAM_LAMBDA_R: i32 = 117;
/// `delta` out of range (SMC-ESO: finite and >= 0; SMC: finite and > 0) `[rad/s]`.
pub const UWML_E_PARAM_DELTA: i32 = 118;
/// `widths` not finite and > 0 `[rad/s]`.
pub const UWML_E_PARAM_WIDTHS: i32 = 119;
/// `theta_max` not finite and > 0 `[N.m]`.
pub const UWML_E_PARAM_THETA_MAX: i32 = 120;

/// The code of a parameter the core's validation named (by its API field name).
pub(crate) fn param_code(field: &str) -> i32 {
    match field {
        "h" => UWML_E_PARAM_H,
        "omega0" => UWML_E_PARAM_OMEGA0,
        "delay_periods" => UWML_E_PARAM_DELAY_PERIODS,
        "tau_max" => UWML_E_PARAM_TAU_MAX,
        "lambda1" => UWML_E_PARAM_LAMBDA1,
        "k10" => UWML_E_PARAM_K10,
        "k20" => UWML_E_PARAM_K20,
        "alpha0" => UWML_E_PARAM_ALPHA0,
        "beta0" => UWML_E_PARAM_BETA0,
        "t_lp" => UWML_E_PARAM_T_LP,
        "a" => UWML_E_PARAM_A,
        "l0" => UWML_E_PARAM_L0,
        "rho0" => UWML_E_PARAM_RHO0,
        "gamma" => UWML_E_PARAM_GAMMA,
        "delta0" => UWML_E_PARAM_DELTA0,
        "epsilon" => UWML_E_PARAM_EPSILON,
        "lambda2" => UWML_E_PARAM_LAMBDA2,
        "lambda_r" => UWML_E_PARAM_LAMBDA_R,
        "delta" => UWML_E_PARAM_DELTA,
        "widths" => UWML_E_PARAM_WIDTHS,
        "theta_max" => UWML_E_PARAM_THETA_MAX,
        "env.pressure_mpa" => UWML_E_PRESSURE,
        "env.temperature_c" => UWML_E_TEMPERATURE,
        _ => UWML_E_INTERNAL,
    }
}

/// The message of `code` (a static NUL-terminated string).
pub(crate) fn message(code: i32) -> &'static core::ffi::CStr {
    match code {
        UWML_OK => c"ok",
        UWML_E_NULL => c"a pointer argument is null",
        UWML_E_NOT_INITIALISED => c"the controller state was not initialised by its init function",
        UWML_E_INPUT_NOT_FINITE => c"a measurement or reference is NaN, infinite or outside the input bounds: zero torque, state unchanged",
        UWML_E_OUTPUT_NOT_FINITE => c"the torque was not finite (inputs far out of range): zero torque written; reset the controller",
        UWML_E_OBSERVER_INIT => c"observer_init must be UWML_OBSERVER_INIT_MEASURED (0) or UWML_OBSERVER_INIT_ZERO (1)",
        UWML_E_TERMS => c"underwater term mask has bits outside UWML_TERMS_ALL (31)",
        UWML_E_PRESSURE => c"pressure_mpa [MPa] must be finite and in [0, 120]",
        UWML_E_TEMPERATURE => c"temperature_c [degC] must be finite and in [-5, 80]",
        UWML_E_CYCLE_TIME => c"the task cycle time differs from the controller period h",
        UWML_E_INTERNAL => c"internal error (please report)",
        UWML_E_ABI_VERSION => c"the library's ABI major version differs from the header's",
        UWML_E_PARAM_H => c"h [s] must be finite, > 0 and <= 1",
        UWML_E_PARAM_OMEGA0 => c"omega0 [rad/s] must be finite and > 0",
        UWML_E_PARAM_DELAY_PERIODS => c"delay_periods [control periods] must be 0 or 1",
        UWML_E_PARAM_TAU_MAX => c"tau_max [N.m] must be > 0 on every joint (INFINITY = no limit)",
        UWML_E_PARAM_LAMBDA1 => c"lambda1 [1/s] must be finite and > 0 on every joint",
        UWML_E_PARAM_K10 => c"k10 [1/s] must be finite and > 0 on every joint",
        UWML_E_PARAM_K20 => c"k20 [1/s^2] must be finite and > 0 on every joint",
        UWML_E_PARAM_ALPHA0 => c"alpha0 [rad^0.5/s^1.5] must be finite and > 0 on every joint",
        UWML_E_PARAM_BETA0 => c"beta0 [rad/s^3] must be finite and > 0 on every joint",
        UWML_E_PARAM_T_LP => c"t_lp [s] must be finite and > 0 on every joint",
        UWML_E_PARAM_A => c"a [1] must be finite and > 0 on every joint",
        UWML_E_PARAM_L0 => c"l0 [1] must be finite and > 0 on every joint",
        UWML_E_PARAM_RHO0 => c"rho0 [1/s] must be finite and > 0 on every joint",
        UWML_E_PARAM_GAMMA => c"gamma must be finite and > 0 on every joint",
        UWML_E_PARAM_DELTA0 => c"delta0 [1] must be finite and >= 0 on every joint",
        UWML_E_PARAM_EPSILON => c"epsilon [1] must be finite and > 0 on every joint",
        UWML_E_PARAM_LAMBDA2 => c"lambda2 must be finite and > 0 on every joint",
        UWML_E_PARAM_LAMBDA_R => c"lambda_r must be finite and > 0 on every joint",
        UWML_E_PARAM_DELTA => c"delta [rad/s] out of range (SMC-ESO: finite, >= 0; SMC: finite, > 0)",
        UWML_E_PARAM_WIDTHS => c"widths [rad/s] must be finite and > 0 on every joint",
        UWML_E_PARAM_THETA_MAX => c"theta_max [N.m] must be finite and > 0 on every joint",
        _ => c"unknown error code",
    }
}

/// The ABI version, `(UWML_ABI_VERSION_MAJOR << 16) | UWML_ABI_VERSION_MINOR`.
#[no_mangle]
pub extern "C" fn uwml_abi_version() -> u32 {
    UWML_ABI_VERSION
}

/// A static, NUL-terminated English message for a return code (never null; unknown codes give
/// "unknown error code"). The caller must not free it.
#[no_mangle]
pub extern "C" fn uwml_error_message(code: i32) -> *const c_char {
    message(code).as_ptr()
}
