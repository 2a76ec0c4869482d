//! A minimal paper-sim closed loop for the ABI tests, independent of the simulator crate: the
//! paper leg's rigid dynamics with the schedule (38) on [20, 40] s and (39) on [60, 80] s
//! (docs/scenarios.md), integrated by RK4 with 10 substeps per control period under a held
//! torque, the reference of eq. (37), q(0) = (0.294, 0.158, −0.105) at rest. The controller is
//! a closure, so the same loop records a Rust run and drives the ABI.

use uwml_core::leg::{LegParams, RigidLeg};
use uwml_core::math::{self, Vec3};
use uwml_core::traj::Gait;

/// One recorded step: measurement, reference and the torque the controller returned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    pub q: Vec3,
    pub dq: Vec3,
    pub q_ref: Vec3,
    pub dq_ref: Vec3,
    pub ddq_ref: Vec3,
    pub tau: Vec3,
}

fn accel(leg: &RigidLeg, t: f64, q: &Vec3, dq: &Vec3, tau: &Vec3) -> Vec3 {
    let w = 0.25 * core::f64::consts::PI;
    let k = if (20.0..=40.0).contains(&t) {
        1.0 + 0.5 * math::sin(w * t)
    } else {
        1.0
    };
    let d = if (60.0..=80.0).contains(&t) {
        50.0 * math::sin(w * t)
    } else {
        0.0
    };
    let rb = leg.rigid_body_terms(q, dq);
    let m = math::mat_scale(k, &rb.m);
    let bias = math::add(&math::scale(k, &math::add(&rb.c_dq, &rb.g)), &[d; 3]);
    math::solve_spd(&m, &math::sub(tau, &bias)).unwrap_or([0.0; 3])
}

fn rk4(leg: &RigidLeg, t: f64, h: f64, q: &mut Vec3, dq: &mut Vec3, tau: &Vec3) {
    let ax = |a: &Vec3, k: f64, b: &Vec3| math::axpy(a, k, b);
    let k1v = *dq;
    let k1a = accel(leg, t, q, dq, tau);
    let (q2, v2) = (ax(q, 0.5 * h, &k1v), ax(dq, 0.5 * h, &k1a));
    let k2a = accel(leg, t + 0.5 * h, &q2, &v2, tau);
    let (q3, v3) = (ax(q, 0.5 * h, &v2), ax(dq, 0.5 * h, &k2a));
    let k3a = accel(leg, t + 0.5 * h, &q3, &v3, tau);
    let (q4, v4) = (ax(q, h, &v3), ax(dq, h, &k3a));
    let k4a = accel(leg, t + h, &q4, &v4, tau);
    for i in 0..3 {
        q[i] += h / 6.0 * (k1v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        dq[i] += h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
    }
}

/// Run `steps` periods of `h` [s]; `control(q, dq, reference) -> tau` is called once a period
/// and `sink` receives every step's record.
pub fn run(
    steps: usize,
    h: f64,
    mut control: impl FnMut(&Vec3, &Vec3, &Vec3, &Vec3, &Vec3) -> Vec3,
    mut sink: impl FnMut(&Record),
) {
    let leg = RigidLeg::new(LegParams::paper());
    let gait = Gait::paper();
    let mut q = [0.294, 0.158, -0.105];
    let mut dq = [0.0; 3];
    for k in 0..steps {
        let t = k as f64 * h;
        let r = gait.joint_ref(t).unwrap_or(uwml_core::traj::JointRef {
            q,
            dq: [0.0; 3],
            ddq: [0.0; 3],
        });
        let tau = control(&q, &dq, &r.q, &r.dq, &r.ddq);
        sink(&Record {
            q,
            dq,
            q_ref: r.q,
            dq_ref: r.dq,
            ddq_ref: r.ddq,
            tau,
        });
        let sub = h / 10.0;
        for j in 0..10 {
            rk4(&leg, t + j as f64 * sub, sub, &mut q, &mut dq, &tau);
        }
    }
}
