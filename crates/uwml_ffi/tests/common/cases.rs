//! The runs the replay checks: each controller on the paper-sim loop with the scenario's run
//! options (zero observer initialisation, no delay), plus ASTSMC-ESO with a torque limit that
//! engages (the anti-windup branches) and with one period of delay.

use uwml_core::control::{
    AfsmcParams, AnyParams, AstSmcEsoParams, ObserverInit, SmcEsoParams, SmcParams,
};

/// A replay case: its file name, the ABI controller id (1 ASTSMC-ESO, 2 SMC-ESO, 3 SMC,
/// 4 AFSMC) and the parameters.
#[allow(dead_code)] // `id` is read by the recorder (examples/record.rs), not by the tests
pub struct Case {
    pub name: &'static str,
    pub id: u32,
    pub params: AnyParams,
}

pub const TAU_LIMIT: [f64; 3] = [60.0, 200.0, 60.0];

pub fn cases() -> [Case; 6] {
    let ast = AstSmcEsoParams {
        observer_init: ObserverInit::Zero,
        ..AstSmcEsoParams::table3()
    };
    [
        Case {
            name: "astsmc_eso",
            id: 1,
            params: AnyParams::AstSmcEso(ast),
        },
        Case {
            name: "astsmc_eso_limit",
            id: 1,
            params: AnyParams::AstSmcEso(AstSmcEsoParams {
                tau_max: Some(TAU_LIMIT),
                ..ast
            }),
        },
        Case {
            name: "astsmc_eso_delay",
            id: 1,
            params: AnyParams::AstSmcEso(AstSmcEsoParams {
                delay_periods: 1,
                ..ast
            }),
        },
        Case {
            name: "smc_eso",
            id: 2,
            params: AnyParams::SmcEso(SmcEsoParams {
                observer_init: ObserverInit::Zero,
                ..SmcEsoParams::table6()
            }),
        },
        Case {
            name: "smc",
            id: 3,
            params: AnyParams::Smc(SmcParams::table6()),
        },
        Case {
            name: "afsmc",
            id: 4,
            params: AnyParams::Afsmc(AfsmcParams::table6()),
        },
    ]
}
