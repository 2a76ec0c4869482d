//! The paper's reference gait and rigid leg dynamics, so a C host can drive and integrate a test
//! plant without re-implementing them.

use super::{finite3, read3, write3};
use crate::codes::*;
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_core::traj::Gait;

/// The paper's reference gait at `t` `[s]` (eq. 37 through the inverse kinematics,
/// docs/scenarios.md): `q` `[rad]`, `dq` `[rad/s]`, `ddq` `[rad/s^2]`, three `double` each. Returns 0,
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
/// `double`, row-major) `[kg.m^2]` and bias `C(q, dq/dt) dq/dt + G(q)` `[N.m]` at `q` `[rad]`, `dq` `[rad/s]` --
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
