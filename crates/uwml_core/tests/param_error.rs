//! The core's one parameter-error type prints field, joint, unit and the allowed range, and
//! never a 300-digit decimal.

use uwml_core::error::{ParamError, ShortF64};

#[test]
fn display_names_field_joint_unit_and_range() {
    let e = ParamError::new("lambda1", "1/s", "finite and > 0", -1.5).at_joint(2);
    assert_eq!(
        e.to_string(),
        "lambda1[joint 2] = -1.5 [1/s]: must be finite and > 0"
    );
    let e = ParamError::new("hydro.cd", "1", "[0, 5]", 7.0);
    assert_eq!(e.to_string(), "hydro.cd = 7 [1]: must be in [0, 5]");
}

#[test]
fn huge_and_tiny_values_print_short_and_exact() {
    let e = ParamError::new("x", "m", "[0, 1]", 1e300);
    assert_eq!(e.to_string(), "x = 1e300 [m]: must be in [0, 1]");
    let e = ParamError::new("x", "m", "[0, 1]", -1.25e-300);
    assert_eq!(e.to_string(), "x = -1.25e-300 [m]: must be in [0, 1]");
    for v in [f64::NAN, f64::INFINITY, 0.0, 1234.5, 0.001] {
        assert_eq!(ShortF64(v).to_string(), format!("{v}"));
    }
}
