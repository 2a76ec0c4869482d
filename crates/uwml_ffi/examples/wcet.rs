//! Execution-time figures of the ABI step (crates/uwml_ffi/BENCH.md; `make -C crates/uwml_ffi
//! bench` runs them):
//!
//! - `wcet count CTRL PATH N`: N steps of controller CTRL from one prepared state that forces
//!   branch path PATH (the state is restored before every step, outside the step). Run under
//!   `valgrind --tool=callgrind --toggle-collect=uwml_<ctrl>_step` for two N and difference the
//!   counts: instructions of one step on that path.
//! - `wcet paths`: the list of CTRL PATH pairs.
//! - `wcet random CTRL N`: N steps from random valid states and inputs (for callgrind's mean).
//! - `wcet timing N`: per controller, the wall-clock distribution of the ABI step over N random
//!   valid states, and the ABI-vs-Rust step time on the paper-sim inputs (median of batches,
//!   alternating, in one run).

#[path = "../tests/common/paper_loop.rs"]
mod paper_loop;

use std::hint::black_box;
use std::time::Instant;
use uwml_core::control::{
    AstSmcEso, AstSmcEsoParams, ControlOutput, Controller, ObserverInit, Reference,
};
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_core::math::Vec3;
use uwml_ffi::*;

type StepFn<S> = unsafe extern "C" fn(
    *mut S,
    *const f64,
    *const f64,
    *const f64,
    *const f64,
    *const f64,
    *mut f64,
) -> i32;

/// Inputs of one step: q, dq, q_ref, dq_ref, ddq_ref.
#[derive(Clone, Copy)]
struct Inputs([Vec3; 5]);

const NOMINAL: Inputs = Inputs([
    [0.30, 0.20, -0.10],
    [0.10, -0.10, 0.05],
    [0.301, 0.199, -0.101],
    [0.11, -0.09, 0.04],
    [0.5, -0.2, 0.1],
]);

/// A small xorshift generator: reproducible, no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn vec(&mut self, lo: f64, hi: f64) -> Vec3 {
        [self.range(lo, hi), self.range(lo, hi), self.range(lo, hi)]
    }
}

fn random_inputs(r: &mut Rng) -> Inputs {
    let q = r.vec(-1.0, 1.0);
    let e = r.vec(-0.05, 0.05);
    Inputs([
        q,
        r.vec(-2.0, 2.0),
        [q[0] + e[0], q[1] + e[1], q[2] + e[2]],
        r.vec(-2.0, 2.0),
        r.vec(-10.0, 10.0),
    ])
}

fn boxed<T>(zero: T) -> Box<T> {
    Box::new(zero)
}

/// Prepared states, one per controller type.
enum Prepared {
    Ast(Box<UwmlAstSmcEso>),
    SmcEso(Box<UwmlSmcEso>),
    Smc(Box<UwmlSmc>),
    Afsmc(Box<UwmlAfsmc>),
}

fn ast_params(tau_max: [f64; 3]) -> UwmlAstSmcEsoParams {
    let mut p = UwmlAstSmcEsoParams::from_core(&AstSmcEsoParams::table3());
    p.tau_max = tau_max;
    p
}

const INF3: [f64; 3] = [f64::INFINITY; 3];

/// Every (controller, path) with its description.
const PATHS: &[(&str, &str, &str)] = &[
    (
        "astsmc_eso",
        "observer_init",
        "first step after init/reset: x̂ initialised, no observer advance",
    ),
    (
        "astsmc_eso",
        "gain_falling",
        "δ > 0: l̇ < 0 (L falling), abs(δ) ≤ δ0 (ρ frozen, the dead zone of (36)), no limit",
    ),
    (
        "astsmc_eso",
        "gain_rising",
        "δ < 0: l̇ > 0 (L rising), abs(δ) ≤ δ0, no limit",
    ),
    (
        "astsmc_eso",
        "rho_adapting",
        "abs(δ) > δ0: second layer ρ̇ = γ abs(δ) active (outside the dead zone)",
    ),
    (
        "astsmc_eso",
        "gain_at_floor",
        "l0 + l < ε: L held at ε, L̇ = 0",
    ),
    (
        "astsmc_eso",
        "limit_active",
        "tau_max = 1 N·m: every joint clipped, anti-windup gates",
    ),
    (
        "astsmc_eso",
        "limit_inactive",
        "tau_max finite but not reached: limit branch, nothing clipped",
    ),
    (
        "astsmc_eso",
        "input_fault",
        "a NaN input: refused, zero torque",
    ),
    ("smc_eso", "observer_init", "first step after init"),
    ("smc_eso", "nominal", "observer advance, sign(s), no limit"),
    ("smc_eso", "limit_active", "tau_max = 1 N·m"),
    ("smc", "inside_layer", "abs(s) < δ: sat(s/δ) linear"),
    ("smc", "outside_layer", "abs(s) > δ: sat(s/δ) = ±1"),
    ("smc", "limit_active", "tau_max = 1 N·m"),
    (
        "afsmc",
        "nominal",
        "fuzzy rule evaluation, adaptation inside the projection bound",
    ),
    ("afsmc", "limit_active", "tau_max = 1 N·m"),
];

fn prepare(ctrl: &str, path: &str) -> (Prepared, Inputs) {
    let mut inputs = NOMINAL;
    let one = [1.0; 3];
    match ctrl {
        "astsmc_eso" => {
            let tau_max = match path {
                "limit_active" => one,
                "limit_inactive" => [1e6; 3],
                _ => INF3,
            };
            let mut c = boxed(UwmlAstSmcEso {
                _opaque: [0; UWML_ASTSMC_ESO_WORDS],
            });
            // SAFETY: valid pointers.
            assert_eq!(
                unsafe { uwml_astsmc_eso_init(&mut *c, &ast_params(tau_max)) },
                UWML_OK
            );
            if path != "observer_init" {
                let mut tau = [0.0; 3];
                let i = NOMINAL.0;
                // SAFETY: valid pointers.
                unsafe {
                    uwml_astsmc_eso_step(
                        &mut *c,
                        i[0].as_ptr(),
                        i[1].as_ptr(),
                        i[2].as_ptr(),
                        i[3].as_ptr(),
                        i[4].as_ptr(),
                        tau.as_mut_ptr(),
                    );
                }
                let st = &mut astsmc_eso_controller(&mut c).unwrap().state;
                match path {
                    "gain_falling" => {
                        st.ueq = [0.0; 3];
                        st.l = [0.0; 3];
                    }
                    "gain_rising" => {
                        st.ueq = [40.0, 40.0, 80.0];
                        st.l = [0.0; 3];
                    }
                    "rho_adapting" => {
                        st.ueq = [300.0, 300.0, 600.0];
                        st.rho = [1.0; 3];
                    }
                    "gain_at_floor" => {
                        st.l = [-0.45; 3];
                        st.ueq = [0.01; 3];
                    }
                    "limit_active" => {
                        st.ueq = [0.0; 3];
                    }
                    "limit_inactive" | "input_fault" => {}
                    _ => panic!("unknown path {path}"),
                }
            }
            if path == "input_fault" {
                inputs.0[0][1] = f64::NAN;
            }
            (Prepared::Ast(c), inputs)
        }
        "smc_eso" => {
            let mut c = boxed(UwmlSmcEso {
                _opaque: [0; UWML_SMC_ESO_WORDS],
            });
            let mut p = std::mem::MaybeUninit::<UwmlSmcEsoParams>::uninit();
            // SAFETY: valid pointers.
            let mut p = unsafe {
                uwml_smc_eso_params_table6(p.as_mut_ptr());
                p.assume_init()
            };
            if path == "limit_active" {
                p.tau_max = one;
            }
            // SAFETY: valid pointers.
            assert_eq!(unsafe { uwml_smc_eso_init(&mut *c, &p) }, UWML_OK);
            if path != "observer_init" {
                let mut tau = [0.0; 3];
                let i = NOMINAL.0;
                // SAFETY: valid pointers.
                unsafe {
                    uwml_smc_eso_step(
                        &mut *c,
                        i[0].as_ptr(),
                        i[1].as_ptr(),
                        i[2].as_ptr(),
                        i[3].as_ptr(),
                        i[4].as_ptr(),
                        tau.as_mut_ptr(),
                    );
                }
            }
            (Prepared::SmcEso(c), inputs)
        }
        "smc" => {
            let mut c = boxed(UwmlSmc {
                _opaque: [0; UWML_SMC_WORDS],
            });
            let mut p = std::mem::MaybeUninit::<UwmlSmcParams>::uninit();
            // SAFETY: valid pointers.
            let mut p = unsafe {
                uwml_smc_params_table6(p.as_mut_ptr());
                p.assume_init()
            };
            if path == "limit_active" {
                p.tau_max = one;
            }
            // SAFETY: valid pointers.
            assert_eq!(unsafe { uwml_smc_init(&mut *c, &p) }, UWML_OK);
            if path == "inside_layer" {
                // s = e2 + λ1 e1 = 0 on every joint: |s| < δ
                inputs.0[2] = inputs.0[0];
                inputs.0[3] = inputs.0[1];
            }
            (Prepared::Smc(c), inputs)
        }
        "afsmc" => {
            let mut c = boxed(UwmlAfsmc {
                _opaque: [0; UWML_AFSMC_WORDS],
            });
            let mut p = std::mem::MaybeUninit::<UwmlAfsmcParams>::uninit();
            // SAFETY: valid pointers.
            let mut p = unsafe {
                uwml_afsmc_params_table6(p.as_mut_ptr());
                p.assume_init()
            };
            if path == "limit_active" {
                p.tau_max = one;
            }
            // SAFETY: valid pointers.
            assert_eq!(unsafe { uwml_afsmc_init(&mut *c, &p) }, UWML_OK);
            (Prepared::Afsmc(c), inputs)
        }
        _ => panic!("unknown controller {ctrl}"),
    }
}

/// `n` steps of `step`, each from a copy of `template` (the copy is outside the step).
fn repeat<S: Copy>(template: &S, work: &mut S, step: StepFn<S>, i: &Inputs, n: usize) -> i32 {
    let step = black_box(step);
    let mut tau = [0.0; 3];
    let mut acc = 0;
    for _ in 0..n {
        *work = *template;
        // SAFETY: valid pointers.
        acc |= unsafe {
            step(
                work,
                i.0[0].as_ptr(),
                i.0[1].as_ptr(),
                i.0[2].as_ptr(),
                i.0[3].as_ptr(),
                i.0[4].as_ptr(),
                tau.as_mut_ptr(),
            )
        };
        black_box(&tau);
    }
    acc
}

// The states are plain words: copying them is what a PLC's online change does too.
impl Clone for Prepared {
    fn clone(&self) -> Self {
        match self {
            Prepared::Ast(c) => Prepared::Ast(Box::new(UwmlAstSmcEso { _opaque: c._opaque })),
            Prepared::SmcEso(c) => Prepared::SmcEso(Box::new(UwmlSmcEso { _opaque: c._opaque })),
            Prepared::Smc(c) => Prepared::Smc(Box::new(UwmlSmc { _opaque: c._opaque })),
            Prepared::Afsmc(c) => Prepared::Afsmc(Box::new(UwmlAfsmc { _opaque: c._opaque })),
        }
    }
}

fn count(ctrl: &str, path: &str, n: usize) {
    let (t, i) = prepare(ctrl, path);
    let mut w = t.clone();
    let rc = match (&t, &mut w) {
        (Prepared::Ast(t), Prepared::Ast(w)) => {
            repeat_words(&t._opaque, &mut w._opaque, uwml_astsmc_eso_step, &i, n)
        }
        (Prepared::SmcEso(t), Prepared::SmcEso(w)) => {
            repeat_words(&t._opaque, &mut w._opaque, uwml_smc_eso_step, &i, n)
        }
        (Prepared::Smc(t), Prepared::Smc(w)) => {
            repeat_words(&t._opaque, &mut w._opaque, uwml_smc_step, &i, n)
        }
        (Prepared::Afsmc(t), Prepared::Afsmc(w)) => {
            repeat_words(&t._opaque, &mut w._opaque, uwml_afsmc_step, &i, n)
        }
        _ => unreachable!(),
    };
    println!("{ctrl} {path}: {n} steps, rc {rc}");
}

/// `repeat` on the raw words (the state types are not `Copy`; their words are).
fn repeat_words<const W: usize, S>(
    t: &[u64; W],
    w: &mut [u64; W],
    step: StepFn<S>,
    i: &Inputs,
    n: usize,
) -> i32 {
    // SAFETY: `S` is the `repr(C)` struct whose only field is `[u64; W]`, so the cast is layout-exact.
    let step: StepFn<[u64; W]> = unsafe { std::mem::transmute(step) };
    repeat(t, w, step, i, n)
}

/// Random valid states: for ASTSMC-ESO the integrators and observer; inputs random.
fn random_run(ctrl: &str, n: usize, mut timing: Option<&mut Vec<f64>>) {
    let mut r = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut t, _) = prepare(
        ctrl,
        if ctrl == "smc" {
            "outside_layer"
        } else if ctrl == "afsmc" || ctrl == "smc_eso" {
            "nominal"
        } else {
            "gain_falling"
        },
    );
    let mut tau = [0.0; 3];
    for _ in 0..n {
        let i = random_inputs(&mut r);
        let t0;
        let rc = match &mut t {
            Prepared::Ast(c) => {
                let st = &mut astsmc_eso_controller(c).unwrap().state;
                st.ueq = r.vec(-400.0, 400.0);
                st.l = r.vec(-0.5, 2.0);
                st.rho = r.vec(0.0, 5.0);
                st.xi = r.vec(-50.0, 50.0);
                st.eso.x = [i.0[0], i.0[1], r.vec(-20.0, 20.0)];
                st.applied.prev1 = r.vec(-100.0, 100.0);
                t0 = Instant::now();
                // SAFETY: valid pointers.
                unsafe {
                    uwml_astsmc_eso_step(
                        &mut **c,
                        i.0[0].as_ptr(),
                        i.0[1].as_ptr(),
                        i.0[2].as_ptr(),
                        i.0[3].as_ptr(),
                        i.0[4].as_ptr(),
                        tau.as_mut_ptr(),
                    )
                }
            }
            Prepared::SmcEso(c) => {
                let st = &mut smc_eso_controller(c).unwrap().state;
                st.eso.x = [i.0[0], i.0[1], r.vec(-20.0, 20.0)];
                st.applied.prev1 = r.vec(-100.0, 100.0);
                t0 = Instant::now();
                // SAFETY: valid pointers.
                unsafe {
                    uwml_smc_eso_step(
                        &mut **c,
                        i.0[0].as_ptr(),
                        i.0[1].as_ptr(),
                        i.0[2].as_ptr(),
                        i.0[3].as_ptr(),
                        i.0[4].as_ptr(),
                        tau.as_mut_ptr(),
                    )
                }
            }
            Prepared::Smc(c) => {
                t0 = Instant::now();
                // SAFETY: valid pointers.
                unsafe {
                    uwml_smc_step(
                        &mut **c,
                        i.0[0].as_ptr(),
                        i.0[1].as_ptr(),
                        i.0[2].as_ptr(),
                        i.0[3].as_ptr(),
                        i.0[4].as_ptr(),
                        tau.as_mut_ptr(),
                    )
                }
            }
            Prepared::Afsmc(c) => {
                let st = &mut afsmc_controller(c).unwrap().state;
                for row in st.theta.iter_mut() {
                    for w in row.iter_mut() {
                        *w = r.range(-400.0, 400.0);
                    }
                }
                t0 = Instant::now();
                // SAFETY: valid pointers.
                unsafe {
                    uwml_afsmc_step(
                        &mut **c,
                        i.0[0].as_ptr(),
                        i.0[1].as_ptr(),
                        i.0[2].as_ptr(),
                        i.0[3].as_ptr(),
                        i.0[4].as_ptr(),
                        tau.as_mut_ptr(),
                    )
                }
            }
        };
        let dt = t0.elapsed().as_secs_f64();
        assert_eq!(rc, UWML_OK);
        assert!(tau.iter().all(|x| x.is_finite()));
        if let Some(v) = timing.as_deref_mut() {
            v.push(dt);
        }
        black_box(&tau);
    }
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn timing(n: usize) {
    // Clock overhead: an empty Instant pair.
    let mut e: Vec<f64> = (0..100_000)
        .map(|_| {
            let t = Instant::now();
            t.elapsed().as_secs_f64()
        })
        .collect();
    let overhead = pct(&mut e, 0.5);
    println!("clock overhead (median of an empty Instant pair): {:.0} ns (included in the figures below)", overhead * 1e9);
    println!("| controller | steps | median | p99 | p99.9 | max |");
    println!("|---|---|---|---|---|---|");
    for ctrl in ["astsmc_eso", "smc_eso", "smc", "afsmc"] {
        let mut v = Vec::with_capacity(n);
        random_run(ctrl, n, Some(&mut v));
        let (m, p99, p999) = (pct(&mut v, 0.5), pct(&mut v, 0.99), pct(&mut v, 0.999));
        let max = v.last().copied().unwrap_or(0.0);
        println!(
            "| {ctrl} | {n} | {:.0} ns | {:.0} ns | {:.0} ns | {:.1} us |",
            m * 1e9,
            p99 * 1e9,
            p999 * 1e9,
            max * 1e6
        );
    }
    // ABI vs Rust on the paper-sim inputs.
    let p = AstSmcEsoParams {
        observer_init: ObserverInit::Zero,
        ..AstSmcEsoParams::table3()
    };
    let mut recs = Vec::new();
    let mut rust = AstSmcEso::new(p, RigidLeg::new(LegParams::paper())).unwrap();
    let mut o = ControlOutput {
        tau: [0.0; 3],
        tau_unlimited: [0.0; 3],
        s: [0.0; 3],
        x_hat: [[0.0; 3]; 3],
        l_gain: [0.0; 3],
        saturated: [false; 3],
        input_fault: false,
    };
    paper_loop::run(
        10_000,
        p.h,
        |q, dq, qr, dqr, ddqr| {
            rust.step_into(
                q,
                dq,
                &Reference {
                    q: *qr,
                    dq: *dqr,
                    ddq: *ddqr,
                },
                &mut o,
            );
            o.tau
        },
        |r| recs.push(*r),
    );
    let cp = UwmlAstSmcEsoParams::from_core(&p);
    let mut c = boxed(UwmlAstSmcEso {
        _opaque: [0; UWML_ASTSMC_ESO_WORDS],
    });
    let step_abi: StepFn<UwmlAstSmcEso> = black_box(uwml_astsmc_eso_step);
    let (mut ta, mut tr) = (Vec::new(), Vec::new());
    for _ in 0..41 {
        // SAFETY: valid pointers.
        unsafe { uwml_astsmc_eso_init(&mut *c, &cp) };
        let t0 = Instant::now();
        let mut tau = [0.0; 3];
        for r in &recs {
            // SAFETY: valid pointers.
            unsafe {
                step_abi(
                    &mut *c,
                    r.q.as_ptr(),
                    r.dq.as_ptr(),
                    r.q_ref.as_ptr(),
                    r.dq_ref.as_ptr(),
                    r.ddq_ref.as_ptr(),
                    tau.as_mut_ptr(),
                )
            };
            black_box(&tau);
        }
        ta.push(t0.elapsed().as_secs_f64() / recs.len() as f64);
        rust.reset();
        let t0 = Instant::now();
        for r in &recs {
            let rf = Reference {
                q: r.q_ref,
                dq: r.dq_ref,
                ddq: r.ddq_ref,
            };
            black_box(&mut rust).step_into(&r.q, &r.dq, &rf, &mut o);
            black_box(&o.tau);
        }
        tr.push(t0.elapsed().as_secs_f64() / recs.len() as f64);
    }
    let (a, r) = (pct(&mut ta, 0.5), pct(&mut tr, 0.5));
    println!("ABI vs Rust (ASTSMC-ESO, paper-sim inputs, 41 alternating batches of {} steps, medians): ABI {:.1} ns, Rust {:.1} ns, ratio {:.3}", recs.len(), a * 1e9, r * 1e9, a / r);
}

/// The Rust step (no ABI) for the instruction comparison: never inlined, so callgrind can count
/// inside it (`--toggle-collect='*rust_step*'`).
#[inline(never)]
fn rust_step(c: &mut AstSmcEso<RigidLeg>, i: &Inputs, o: &mut ControlOutput) {
    let r = Reference {
        q: i.0[2],
        dq: i.0[3],
        ddq: i.0[4],
    };
    c.step_into(&i.0[0], &i.0[1], &r, o);
}

/// `n` Rust steps of ASTSMC-ESO (rigid model) from the state of path `gain_falling`.
fn count_rust(n: usize) {
    let p = AstSmcEsoParams::table3();
    let mut c = AstSmcEso::new(p, RigidLeg::new(LegParams::paper())).unwrap();
    let mut o = ControlOutput {
        tau: [0.0; 3],
        tau_unlimited: [0.0; 3],
        s: [0.0; 3],
        x_hat: [[0.0; 3]; 3],
        l_gain: [0.0; 3],
        saturated: [false; 3],
        input_fault: false,
    };
    rust_step(&mut c, &NOMINAL, &mut o);
    c.state.ueq = [0.0; 3];
    c.state.l = [0.0; 3];
    let template = c.state;
    for _ in 0..n {
        c.state = template;
        rust_step(black_box(&mut c), black_box(&NOMINAL), &mut o);
        black_box(&o);
    }
    println!("rust astsmc_eso gain_falling: {n} steps");
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| a.get(i).map(String::as_str).unwrap_or("");
    match arg(0) {
        "count" => count(arg(1), arg(2), arg(3).parse().unwrap_or(1000)),
        "count_rust" => count_rust(arg(1).parse().unwrap_or(1000)),
        "paths" => {
            for (c, p, d) in PATHS {
                println!("{c}\t{p}\t{d}");
            }
        }
        "random" => {
            random_run(arg(1), arg(2).parse().unwrap_or(100_000), None);
            println!("{} random: done", arg(1));
        }
        "timing" => timing(arg(1).parse().unwrap_or(1_000_000)),
        _ => eprintln!("usage: wcet count CTRL PATH N | paths | random CTRL N | timing N"),
    }
}
