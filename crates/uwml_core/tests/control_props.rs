//! Property tests (proptest): finite bounded inputs give finite torques, within `tau_max`
//! when one is set, for every controller and any sequence of inputs.

use proptest::prelude::*;
use uwml_core::control::{
    AfsmcParams, AnyParams, AstSmcEsoParams, Controller, ObserverInit, Reference, SmcEsoParams,
    SmcParams,
};
use uwml_core::leg::LegParams;

fn vec3(lim: f64) -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-lim..lim)
}

fn sample() -> impl Strategy<Value = ([f64; 3], [f64; 3], Reference)> {
    (vec3(3.0), vec3(20.0), vec3(3.0), vec3(20.0), vec3(200.0)).prop_map(
        |(q, dq, qr, dqr, ddqr)| {
            (
                q,
                dq,
                Reference {
                    q: qr,
                    dq: dqr,
                    ddq: ddqr,
                },
            )
        },
    )
}

fn params(which: u8, tau_max: Option<[f64; 3]>, delay: u8, zero: bool) -> AnyParams {
    let init = if zero {
        ObserverInit::Zero
    } else {
        ObserverInit::Measured
    };
    match which % 5 {
        0 => AnyParams::AstSmcEso(AstSmcEsoParams {
            tau_max,
            delay_periods: delay,
            observer_init: init,
            ..AstSmcEsoParams::table3()
        }),
        1 => AnyParams::AstSmcEso(AstSmcEsoParams {
            tau_max,
            delay_periods: delay,
            observer_init: init,
            ..AstSmcEsoParams::table6()
        }),
        2 => AnyParams::SmcEso(SmcEsoParams {
            tau_max,
            delay_periods: delay,
            observer_init: init,
            ..SmcEsoParams::table6()
        }),
        3 => AnyParams::Smc(SmcParams {
            tau_max,
            delay_periods: delay,
            ..SmcParams::table6()
        }),
        _ => AnyParams::Afsmc(AfsmcParams {
            tau_max,
            delay_periods: delay,
            ..AfsmcParams::table6()
        }),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn finite_inputs_give_finite_limited_torques(
        which in 0u8..5,
        limit in prop::option::of(prop::array::uniform3(0.1f64..500.0)),
        delay in 0u8..2,
        zero in any::<bool>(),
        steps in prop::collection::vec(sample(), 1..40),
    ) {
        let mut c = params(which, limit, delay, zero).build(LegParams::paper()).unwrap();
        for (q, dq, r) in &steps {
            let out = c.step(q, dq, r);
            prop_assert!(!out.input_fault);
            for i in 0..3 {
                prop_assert!(out.tau[i].is_finite(), "tau = {:?}", out.tau);
                if let Some(m) = limit {
                    prop_assert!(out.tau[i].abs() <= m[i], "tau = {:?} limit {:?}", out.tau, m);
                    prop_assert_eq!(out.saturated[i], out.tau_unlimited[i].abs() > m[i]);
                }
            }
        }
    }

    #[test]
    fn reset_replays_identically(which in 0u8..5, steps in prop::collection::vec(sample(), 1..20)) {
        let mut c = params(which, None, 0, false).build(LegParams::paper()).unwrap();
        let first: Vec<_> = steps.iter().map(|(q, dq, r)| c.step(q, dq, r).tau).collect();
        c.reset();
        let second: Vec<_> = steps.iter().map(|(q, dq, r)| c.step(q, dq, r).tau).collect();
        prop_assert_eq!(first, second);
    }
}
