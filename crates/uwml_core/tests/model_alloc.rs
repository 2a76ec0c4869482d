//! Zero heap allocations in the leg model and trajectory evaluation (counting global
//! allocator). The core has no `alloc` dependency at all; this guards the hot paths the
//! controllers and plants call every step in case that ever changes.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use uwml_core::leg::LegParams;
use uwml_core::traj::{Gait, QuinticMove};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn model_and_trajectory_do_not_allocate() {
    let leg = LegParams::paper();
    let gait = Gait::paper();
    let mv = QuinticMove::new([0.0; 3], [0.3, 0.4, -0.3], 2.0).unwrap();
    let mut acc = 0.0;
    let before = ALLOCS.load(Ordering::SeqCst);
    for k in 0..1000 {
        let t = k as f64 * 1e-3;
        let r = gait.joint_ref(t).unwrap();
        let terms = leg.rigid_body_terms(&r.q, &r.dq);
        let c = leg.coriolis_matrix(&r.q, &r.dq);
        let tau = leg.inverse_dynamics(&r.q, &r.dq, &r.ddq);
        let p = leg.fk(&r.q);
        let q = leg.ik(&p).unwrap();
        let j = leg.jacobian(&q);
        let jd = leg.jacobian_dot_qdot(&q, &r.dq);
        let g = leg.gravity(&q);
        let (_, jv) = leg.point_jacobian(&q, 3, &leg.links[2].com);
        let e = mv.eval(t);
        acc += terms.m[0][0] + c[1][2] + tau[1] + j[0][0] + jd[2] + g[1] + jv[2][1] + e.q[0];
        let _ = leg.ik(&[0.0, 5.0, 0.0]); // error path
        let _ = leg.validate();
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "heap allocations in the model hot paths");
}
