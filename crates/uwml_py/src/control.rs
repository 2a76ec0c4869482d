//! Python bindings of the controllers (docs/api.md): parameter sets `AstSmcEsoParams`,
//! `SmcEsoParams`, `SmcParams`, `AfsmcParams` (`table3()` / `table6()`, field getters,
//! `replace(**changes)` which validates), the controllers `AstSmcEso`, `SmcEso`, `Smc`, `Afsmc`
//! stepping on the paper's rigid nominal model, and `validate_gains`.
//!
//! Every bad value is a `ValueError` naming the field, its unit and the allowed range (the
//! core's `ParamError`); an unknown field in `replace` is a `TypeError` listing the fields.
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadwriteArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uwml_core::control::{
    self as core_ctl, AnyParams, Controller, ControllerKind, ObserverInit, ParamError, Reference,
};
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_gains as gains_file;

use crate::errors::{mat3_to_py, scalar, vec3, vec3_generic, vec3_to_py};
use crate::stepargs::{self, Ndarray, Out3};

type Arr1<'py> = Bound<'py, PyArray1<f64>>;
type Arr2<'py> = Bound<'py, PyArray2<f64>>;

fn param_error(class: &str, e: ParamError) -> PyErr {
    PyValueError::new_err(format!("{class}: {e}"))
}

/// A per-joint field: a (3,) array-like, or a scalar applied to every joint.
fn joint_field(name: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    if let Ok(x) = v.extract::<f64>() {
        if !x.is_finite() {
            return Err(PyValueError::new_err(format!("{name} = {x} is not finite")));
        }
        return Ok([x; 3]);
    }
    vec3(name, v)
}

fn observer_init_field(v: &Bound<'_, PyAny>) -> PyResult<ObserverInit> {
    let s: String = v.extract().map_err(|_| {
        PyTypeError::new_err("observer_init: expected the string \"measured\" or \"zero\"")
    })?;
    ObserverInit::from_name(&s).ok_or_else(|| {
        PyValueError::new_err(format!(
            "observer_init = {s:?}: must be \"measured\" or \"zero\""
        ))
    })
}

fn delay_field(v: &Bound<'_, PyAny>) -> PyResult<u8> {
    let d: i64 = v.extract().map_err(|_| {
        PyTypeError::new_err("delay_periods: expected the integer 0 or 1 [control periods]")
    })?;
    if d == 0 || d == 1 {
        Ok(d as u8)
    } else {
        Err(PyValueError::new_err(format!(
            "delay_periods = {d} [control periods]: must be 0 or 1"
        )))
    }
}

fn tau_max_field(v: &Bound<'_, PyAny>) -> PyResult<Option<[f64; 3]>> {
    if v.is_none() {
        Ok(None)
    } else {
        Ok(Some(joint_field("tau_max", v)?))
    }
}

fn unknown_field(class: &str, name: &str, fields: &[&str]) -> PyErr {
    PyTypeError::new_err(format!(
        "{class}.replace: unknown field {name:?}; fields: {}",
        fields.join(", ")
    ))
}

fn vec3_repr(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

fn tau_max_repr(t: &Option<[f64; 3]>) -> String {
    match t {
        None => "None".into(),
        Some(v) => vec3_repr(v),
    }
}

/// Generates a frozen params pyclass: getters, `replace`, `__repr__`, `__eq__`. Fields beyond
/// the scalar/joint ones (observer_init) come in as whole methods and closures, because
/// `#[pymethods]` sees its block before any nested macro would expand.
macro_rules! params_class {
    (
        $py:ident, $core:ty, $variant:ident, $pyname:literal, $doc:literal,
        ctors { $($ctor:ident => $ctor_doc:literal),* },
        default = $default:ident,
        scalars { $($s:ident : $s_unit:literal),* },
        joints { $($j:ident : $j_unit:literal),* },
        extra_fields [ $($ef:literal),* ],
        extra_replace = $extra_replace:expr,
        extra_repr = $extra_repr:expr,
        extra_methods { $($extra:tt)* }
    ) => {
        #[doc = $doc]
        #[pyclass(frozen, eq, module = "uwml._uwml", name = $pyname)]
        #[derive(Clone, PartialEq)]
        pub struct $py {
            pub inner: $core,
        }

        impl $py {
            const FIELDS: &'static [&'static str] = &[
                $(stringify!($s),)* $(stringify!($j),)* $($ef,)* "delay_periods", "tau_max"
            ];
        }

        #[pymethods]
        impl $py {
            #[new]
            fn py_new() -> Self {
                $py { inner: <$core>::$default() }
            }
            $(
                #[doc = $ctor_doc]
                #[staticmethod]
                fn $ctor() -> Self {
                    $py { inner: <$core>::$ctor() }
                }
            )*
            $(
                #[doc = concat!("`", stringify!($s), "` [", $s_unit, "].")]
                #[getter]
                fn $s(&self) -> f64 {
                    self.inner.$s
                }
            )*
            $(
                #[doc = concat!("`", stringify!($j), "` per joint [", $j_unit, "], shape (3,).")]
                #[getter]
                fn $j<'py>(&self, py: Python<'py>) -> Arr1<'py> {
                    vec3_to_py(py, &self.inner.$j)
                }
            )*
            /// Actuation delay [control periods], 0 or 1.
            #[getter]
            fn delay_periods(&self) -> u8 {
                self.inner.delay_periods
            }
            /// Symmetric torque limit per joint [N·m], shape (3,), or None (unlimited).
            #[getter]
            fn tau_max<'py>(&self, py: Python<'py>) -> Option<Arr1<'py>> {
                self.inner.tau_max.as_ref().map(|t| vec3_to_py(py, t))
            }
            $($extra)*

            /// A copy with the given fields changed, validated (ValueError naming field, unit
            /// and allowed range; TypeError for an unknown field). Per-joint fields accept a
            /// (3,) array-like or a scalar for all joints.
            #[pyo3(signature = (**changes))]
            fn replace(&self, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
                let mut p = self.inner;
                if let Some(d) = changes {
                    for (k, v) in d.iter() {
                        let key: String = k.extract()?;
                        match key.as_str() {
                            $(stringify!($s) => { p.$s = scalar(stringify!($s), &v)?; })*
                            $(stringify!($j) => { p.$j = joint_field(stringify!($j), &v)?; })*
                            "delay_periods" => { p.delay_periods = delay_field(&v)?; }
                            "tau_max" => { p.tau_max = tau_max_field(&v)?; }
                            other => {
                                let handled: PyResult<bool> = ($extra_replace)(&mut p, other, &v);
                                if !handled? {
                                    return Err(unknown_field($pyname, other, Self::FIELDS));
                                }
                            }
                        }
                    }
                }
                p.validate().map_err(|e| param_error($pyname, e))?;
                Ok($py { inner: p })
            }

            /// Field names, in order.
            #[staticmethod]
            fn fields() -> Vec<&'static str> {
                Self::FIELDS.to_vec()
            }

            /// The names of the gains (the fields a gains file carries: every field but `h`,
            /// `observer_init`, `delay_periods` and `tau_max`), in order.
            #[staticmethod]
            fn gain_fields() -> Vec<&'static str> {
                gains_file::gain_fields(ControllerKind::$variant).iter().map(|f| f.name).collect()
            }

            /// Every field as a plain dict (floats, lists of 3 floats, str, int, None):
            /// `from_dict(p.to_dict()) == p`.
            fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
                to_dict(slf.as_any(), Self::FIELDS)
            }

            /// The class default with the fields of `d` changed (validated like `replace`;
            /// TypeError for an unknown field).
            #[staticmethod]
            fn from_dict(d: &Bound<'_, PyDict>) -> PyResult<Self> {
                $py { inner: <$core>::$default() }.replace(Some(d))
            }

            /// The gains file of these gains (TOML: `controller = "...",` and a `[gains]` table;
            /// docs/tuning.md): written to `path` when given, and returned as text. `header`
            /// becomes `#` comment lines at the top (e.g. how the gains were obtained).
            #[pyo3(signature = (path=None, header=""))]
            fn to_toml(&self, path: Option<std::path::PathBuf>, header: &str) -> PyResult<String> {
                let text = gains_file::to_text(&AnyParams::$variant(self.inner), header);
                if let Some(p) = path {
                    std::fs::write(&p, &text).map_err(|e| {
                        pyo3::exceptions::PyOSError::new_err(format!("{}: cannot write: {e}", p.display()))
                    })?;
                }
                Ok(text)
            }

            /// Read a gains file (its `controller` must be this class's): the gains from the
            /// file, every other field (`h`, `observer_init`, `delay_periods`, `tau_max`) from
            /// `base` (default: the class default). ValueError naming the file and key for a
            /// bad file — the same rules and messages as `uwml rt` (a file carrying a field that
            /// is not a gain is refused).
            #[staticmethod]
            #[pyo3(signature = (path, base=None))]
            fn from_toml(path: std::path::PathBuf, base: Option<PyRef<'_, Self>>) -> PyResult<Self> {
                let base = base.map(|b| b.inner).unwrap_or_else(<$core>::$default);
                let text = uwml_gains::read_input(&path).map_err(|e| {
                    pyo3::exceptions::PyOSError::new_err(format!("{}: cannot read: {e}", path.display()))
                })?;
                match gains_file::read_text(&text, Some(ControllerKind::$variant), |_| AnyParams::$variant(base)) {
                    Ok(AnyParams::$variant(p)) => Ok($py { inner: p }),
                    Ok(_) => unreachable!("read_text checks the controller"),
                    Err(e) => Err(PyValueError::new_err(format!("{}: {e}", path.display()))),
                }
            }

            fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (&'static str, Bound<'py, PyDict>))> {
                let f = slf.py().import("uwml._uwml")?.getattr("_params_from_dict")?;
                Ok((f, ($pyname, to_dict(slf.as_any(), Self::FIELDS)?)))
            }

            fn __copy__(&self) -> Self {
                self.clone()
            }

            fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
                self.clone()
            }

            fn __repr__(&self) -> String {
                let mut parts: Vec<String> = Vec::new();
                $(parts.push(format!("{}={}", stringify!($s), self.inner.$s));)*
                $(parts.push(format!("{}={}", stringify!($j), vec3_repr(&self.inner.$j)));)*
                let extra: Vec<String> = ($extra_repr)(&self.inner);
                parts.extend(extra);
                parts.push(format!("delay_periods={}", self.inner.delay_periods));
                parts.push(format!("tau_max={}", tau_max_repr(&self.inner.tau_max)));
                format!("{}({})", $pyname, parts.join(", "))
            }
        }
    };
}

/// Every field of a parameter object as a plain dict (ndarrays as lists).
fn to_dict<'py>(obj: &Bound<'py, PyAny>, fields: &[&str]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(obj.py());
    for f in fields {
        let v = obj.getattr(*f)?;
        let v = if v.hasattr("tolist")? {
            v.call_method0("tolist")?
        } else {
            v
        };
        d.set_item(*f, v)?;
    }
    Ok(d)
}

/// Unpickling: the parameter class named `class` from its `to_dict`.
#[pyfunction]
fn _params_from_dict<'py>(
    py: Python<'py>,
    class: &str,
    d: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match class {
        "AstSmcEsoParams" => Bound::new(py, AstSmcEsoParams::from_dict(d)?)?.into_any(),
        "SmcEsoParams" => Bound::new(py, SmcEsoParams::from_dict(d)?)?.into_any(),
        "SmcParams" => Bound::new(py, SmcParams::from_dict(d)?)?.into_any(),
        "AfsmcParams" => Bound::new(py, AfsmcParams::from_dict(d)?)?.into_any(),
        other => {
            return Err(PyValueError::new_err(format!(
                "unknown parameter class {other:?}"
            )))
        }
    })
}

fn set_observer_init(p: &mut ObserverInit, key: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    if key == "observer_init" {
        *p = observer_init_field(v)?;
        Ok(true)
    } else {
        Ok(false)
    }
}

params_class!(
    AstSmcEsoParams, core_ctl::AstSmcEsoParams, AstSmcEso, "AstSmcEsoParams",
    "ASTSMC-ESO parameters (eqs. 13–36, docs/control.md): `table3()` (simulation) or `table6()` (experiment).",
    ctors {
        table3 => "Table 3 (Section 5) with ω0 = 60, h = 1 ms, observer_init \"measured\".",
        table6 => "Table 6 (Section 6) with ω0 = 60, h = 1 ms, observer_init \"measured\"."
    },
    default = table3,
    scalars { h: "s", omega0: "rad/s" },
    joints {
        lambda1: "1/s", k10: "1/s", k20: "1/s²", alpha0: "rad^½/s^3/2", beta0: "rad/s³",
        t_lp: "s", a: "1", l0: "1", rho0: "1/s", gamma: "1/s²", delta0: "1", epsilon: "1"
    },
    extra_fields ["observer_init"],
    extra_replace = |p: &mut core_ctl::AstSmcEsoParams, k: &str, v: &Bound<'_, PyAny>| set_observer_init(&mut p.observer_init, k, v),
    extra_repr = |p: &core_ctl::AstSmcEsoParams| vec![format!("observer_init={:?}", p.observer_init.name())],
    extra_methods {
        /// Observer initialisation: "measured" (x̂ = (q, q̇, 0)) or "zero" (x̂ = 0).
        #[getter]
        fn observer_init(&self) -> &'static str {
            self.inner.observer_init.name()
        }
    }
);

params_class!(
    SmcEsoParams, core_ctl::SmcEsoParams, SmcEso, "SmcEsoParams",
    "SMC-ESO parameters (eqs. 17–19): `table6()` = SMC's Table 6 gains with ω0 = 60 (docs/control.md); delta = 0 is sign(s) as (19).",
    ctors { table6 => "SMC's Table 6 gains, ω0 = 60, delta = 0 (sign)." },
    default = table6,
    scalars { h: "s", omega0: "rad/s" },
    joints { lambda1: "1/s", lambda2: "1/s", lambda_r: "rad/s²", delta: "rad/s" },
    extra_fields ["observer_init"],
    extra_replace = |p: &mut core_ctl::SmcEsoParams, k: &str, v: &Bound<'_, PyAny>| set_observer_init(&mut p.observer_init, k, v),
    extra_repr = |p: &core_ctl::SmcEsoParams| vec![format!("observer_init={:?}", p.observer_init.name())],
    extra_methods {
        /// Observer initialisation: "measured" (x̂ = (q, q̇, 0)) or "zero" (x̂ = 0).
        #[getter]
        fn observer_init(&self) -> &'static str {
            self.inner.observer_init.name()
        }
    }
);

params_class!(
    SmcParams, core_ctl::SmcParams, Smc, "SmcParams",
    "SMC parameters (eq. 40 with boundary layer): `table6()`.",
    ctors { table6 => "Table 6: λ1 = (400, 600, 600), λ2 = (10, 20, 8), λr = (150, 180, 100), δ = 0.1." },
    default = table6,
    scalars { h: "s" },
    joints { lambda1: "1/s", lambda2: "N·m·s/rad", lambda_r: "N·m", delta: "rad/s" },
    extra_fields [],
    extra_replace = |_p: &mut core_ctl::SmcParams, _k: &str, _v: &Bound<'_, PyAny>| -> PyResult<bool> { Ok(false) },
    extra_repr = |_p: &core_ctl::SmcParams| -> Vec<String> { Vec::new() },
    extra_methods {}
);

params_class!(
    AfsmcParams, core_ctl::AfsmcParams, Afsmc, "AfsmcParams",
    "AFSMC parameters (eqs. 41–44): `table6()`.",
    ctors { table6 => "Table 6: λ1 = (400, 600, 600), λ2 = (10, 20, 8), Γ = 1500; widths of (44); θmax = 500 N·m." },
    default = table6,
    scalars { h: "s" },
    joints { lambda1: "1/s", lambda2: "N·m·s/rad", gamma: "N·m/rad", widths: "rad/s", theta_max: "N·m" },
    extra_fields [],
    extra_replace = |_p: &mut core_ctl::AfsmcParams, _k: &str, _v: &Bound<'_, PyAny>| -> PyResult<bool> { Ok(false) },
    extra_repr = |_p: &core_ctl::AfsmcParams| -> Vec<String> { Vec::new() },
    extra_methods {}
);

/// Read a (3,) step argument: [`vec3`] with the ndarray type fetched once for the five
/// arguments of a step. The common forms (exact tuple/list of numbers, exact float64 ndarray)
/// go through [`stepargs::vec3`], everything else — and any non-finite value, so the error
/// message is the same whatever the form — through [`vec3_generic`].
#[inline(always)]
fn vec3_fast(name: &str, obj: &Bound<'_, PyAny>, nd: Ndarray) -> PyResult<[f64; 3]> {
    match stepargs::vec3(obj, nd) {
        Some(v) => Ok(v),
        None => vec3_generic(name, obj),
    }
}

/// The reference and measurement of one step from Python arguments.
#[inline(always)]
fn step_inputs(
    q: &Bound<'_, PyAny>,
    dq: &Bound<'_, PyAny>,
    q_ref: &Bound<'_, PyAny>,
    dq_ref: &Bound<'_, PyAny>,
    ddq_ref: &Bound<'_, PyAny>,
    nd: Ndarray,
) -> PyResult<([f64; 3], [f64; 3], Reference)> {
    let q = vec3_fast("q", q, nd)?;
    let dq = vec3_fast("dq", dq, nd)?;
    let r = Reference {
        q: vec3_fast("q_ref", q_ref, nd)?,
        dq: vec3_fast("dq_ref", dq_ref, nd)?,
        ddq: vec3_fast("ddq_ref", ddq_ref, nd)?,
    };
    if let Some((name, norm, bound, unit)) = uwml_core::control::input_out_of_bounds(&q, &dq, &r) {
        return Err(out_of_bounds(name, norm, bound, unit));
    }
    Ok((q, dq, r))
}

/// The error of a step input outside the physical bounds (the step is not run, so the
/// controller's state is unchanged).
#[cold]
#[inline(never)]
fn out_of_bounds(name: &str, norm: f64, bound: f64, unit: &str) -> PyErr {
    PyValueError::new_err(format!(
        "{name}: norm over the 3 joints {} {unit} exceeds the input bound {} {unit} \
         (docs/control.md, \"Input bounds\"); the step was refused and the controller's state \
         is unchanged",
        crate::batch::fmt_g(norm),
        crate::batch::fmt_g(bound)
    ))
}

/// `step_into`'s `out` when it is not an exact, writeable float64 ndarray of shape (3,): an
/// ndarray subclass is written through rust-numpy's checked (borrow-tracked) view; anything
/// else is refused with the reason. Called before the step, so a bad `out` advances nothing.
#[cold]
#[inline(never)]
fn out_checked<'py>(out: &Bound<'py, PyAny>) -> PyResult<PyReadwriteArray1<'py, f64>> {
    let arr = out.cast::<PyArray1<f64>>().map_err(|_| {
        PyTypeError::new_err("out: expected a float64 numpy array of shape (3,) [N·m]")
    })?;
    if arr.len() != 3 {
        return Err(PyValueError::new_err(format!(
            "out: expected shape (3,), got shape ({},)",
            arr.len()
        )));
    }
    arr.try_readwrite()
        .map_err(|e| PyValueError::new_err(format!("out: not writeable ({e})")))
}

/// Generates a controller pyclass over the core controller on the paper's rigid nominal model.
macro_rules! controller_class {
    ($py:ident, $core:ident, $params:ident, $pyname:literal, $doc:literal, extra_methods { $($extra:tt)* }) => {
        #[doc = $doc]
        #[pyclass(module = "uwml._uwml", name = $pyname)]
        pub struct $py {
            pub inner: core_ctl::$core<RigidLeg>,
        }

        impl $py {
            pub fn any_params(&self) -> AnyParams {
                AnyParams::$core(*self.inner.params())
            }
        }

        #[pymethods]
        impl $py {
            #[new]
            #[pyo3(signature = (params=None))]
            fn py_new(params: Option<PyRef<'_, $params>>) -> PyResult<Self> {
                let p = params.map(|p| p.inner).unwrap_or_default();
                let inner = core_ctl::$core::new(p, RigidLeg::new(LegParams::paper()))
                    .map_err(|e| param_error($pyname, e))?;
                Ok($py { inner })
            }
            /// One control period: measurement q [rad], dq [rad/s] and the reference
            /// q_ref [rad], dq_ref [rad/s], ddq_ref [rad/s²] (each shape (3,)) → torque [N·m].
            /// Each input is any array-like of 3 finite numbers; float64 arrays (any stride)
            /// and tuples or lists of floats are read directly, the rest via numpy.asarray.
            /// ValueError naming the argument for another shape or a non-finite value (the
            /// controller does not advance).
            fn step<'py>(
                &mut self,
                py: Python<'py>,
                q: &Bound<'py, PyAny>,
                dq: &Bound<'py, PyAny>,
                q_ref: &Bound<'py, PyAny>,
                dq_ref: &Bound<'py, PyAny>,
                ddq_ref: &Bound<'py, PyAny>,
            ) -> PyResult<Arr1<'py>> {
                let (q, dq, r) = step_inputs(q, dq, q_ref, dq_ref, ddq_ref, Ndarray::get(py))?;
                let out = self.inner.step(&q, &dq, &r);
                Ok(vec3_to_py(py, &out.tau))
            }
            /// `step` writing the torque [N·m] into `out`, a writeable float64 numpy array of
            /// shape (3,), any stride (no allocation per call: the low-overhead variant for
            /// numpy loops). Inputs and errors as for `step`. `out` and the inputs are checked
            /// before the step (TypeError/ValueError naming `out`), so a refused call changes
            /// neither the controller nor `out`; `out` may be one of the inputs.
            fn step_into(
                &mut self,
                out: &Bound<'_, PyAny>,
                q: &Bound<'_, PyAny>,
                dq: &Bound<'_, PyAny>,
                q_ref: &Bound<'_, PyAny>,
                dq_ref: &Bound<'_, PyAny>,
                ddq_ref: &Bound<'_, PyAny>,
            ) -> PyResult<()> {
                let nd = Ndarray::get(out.py());
                let (q, dq, r) = step_inputs(q, dq, q_ref, dq_ref, ddq_ref, nd)?;
                match Out3::check(out, nd) {
                    Some(o) => o.write(&self.inner.step(&q, &dq, &r).tau),
                    None => {
                        let mut w = out_checked(out)?;
                        let tau = self.inner.step(&q, &dq, &r).tau;
                        let mut view = w.as_array_mut();
                        for (i, t) in tau.iter().enumerate() {
                            view[i] = *t;
                        }
                    }
                }
                Ok(())
            }
            /// `step` with the torque [N·m] returned as a tuple of 3 floats (no numpy array
            /// built: the low-overhead variant without numpy). Inputs and errors as for `step`.
            fn step_tuple(
                &mut self,
                py: Python<'_>,
                q: &Bound<'_, PyAny>,
                dq: &Bound<'_, PyAny>,
                q_ref: &Bound<'_, PyAny>,
                dq_ref: &Bound<'_, PyAny>,
                ddq_ref: &Bound<'_, PyAny>,
            ) -> PyResult<(f64, f64, f64)> {
                let (q, dq, r) = step_inputs(q, dq, q_ref, dq_ref, ddq_ref, Ndarray::get(py))?;
                let tau = self.inner.step(&q, &dq, &r).tau;
                Ok((tau[0], tau[1], tau[2]))
            }
            /// Back to the initial state (the next step initialises the observer again).
            fn reset(&mut self) {
                self.inner.reset();
            }
            /// The parameters (a copy).
            #[getter]
            fn params(&self) -> $params {
                $params { inner: *self.inner.params() }
            }
            $($extra)*
            fn __repr__(&self) -> String {
                format!("{}(params={})", $pyname, $params { inner: *self.inner.params() }.__repr__())
            }
        }
    };
}

controller_class!(AstSmcEso, AstSmcEso, AstSmcEsoParams, "AstSmcEso",
    "ASTSMC-ESO on the paper's rigid nominal model; default parameters Table 3.",
    extra_methods {
        /// Observer state (3×3): rows x̂1 [rad], x̂2 [rad/s], x̂3 [rad/s²] (zeros before the
        /// first step).
        #[getter]
        fn x_hat<'py>(&self, py: Python<'py>) -> Arr2<'py> {
            mat3_to_py(py, &self.inner.state.eso.x)
        }
        /// The adaptive function L = max(l0 + l, ε) of each joint (32), shape (3,): the
        /// value the next step uses (l0 before the first step).
        #[getter(L)]
        fn l_gain<'py>(&self, py: Python<'py>) -> Arr1<'py> {
            let l = [
                self.inner.adaptation(0).l_gain,
                self.inner.adaptation(1).l_gain,
                self.inner.adaptation(2).l_gain,
            ];
            vec3_to_py(py, &l)
        }
    }
);
controller_class!(SmcEso, SmcEso, SmcEsoParams, "SmcEso",
    "SMC-ESO on the paper's rigid nominal model; default SmcEsoParams.table6().",
    extra_methods {
        /// Observer state (3×3): rows x̂1 [rad], x̂2 [rad/s], x̂3 [rad/s²].
        #[getter]
        fn x_hat<'py>(&self, py: Python<'py>) -> Arr2<'py> {
            mat3_to_py(py, &self.inner.state.eso.x)
        }
    }
);
controller_class!(
    Smc,
    Smc,
    SmcParams,
    "Smc",
    "SMC with boundary layer (eq. 40); default Table 6.",
    extra_methods {}
);
controller_class!(
    Afsmc,
    Afsmc,
    AfsmcParams,
    "Afsmc",
    "AFSMC (eqs. 41–44); default Table 6.",
    extra_methods {}
);

/// Extract the parameters of any controller (or parameter object).
pub fn any_params(obj: &Bound<'_, PyAny>) -> PyResult<AnyParams> {
    if let Ok(c) = obj.cast::<AstSmcEso>() {
        return Ok(c.borrow().any_params());
    }
    if let Ok(c) = obj.cast::<SmcEso>() {
        return Ok(c.borrow().any_params());
    }
    if let Ok(c) = obj.cast::<Smc>() {
        return Ok(c.borrow().any_params());
    }
    if let Ok(c) = obj.cast::<Afsmc>() {
        return Ok(c.borrow().any_params());
    }
    if let Ok(p) = obj.cast::<AstSmcEsoParams>() {
        return Ok(AnyParams::AstSmcEso(p.get().inner));
    }
    if let Ok(p) = obj.cast::<SmcEsoParams>() {
        return Ok(AnyParams::SmcEso(p.get().inner));
    }
    if let Ok(p) = obj.cast::<SmcParams>() {
        return Ok(AnyParams::Smc(p.get().inner));
    }
    if let Ok(p) = obj.cast::<AfsmcParams>() {
        return Ok(AnyParams::Afsmc(p.get().inner));
    }
    Err(PyTypeError::new_err(
        "controller: expected AstSmcEso, SmcEso, Smc or Afsmc (or their parameter objects)",
    ))
}

/// The name of the controller behind `p`.
pub fn controller_name(p: &AnyParams) -> &'static str {
    match p {
        AnyParams::AstSmcEso(_) => "AstSmcEso",
        AnyParams::SmcEso(_) => "SmcEso",
        AnyParams::Smc(_) => "Smc",
        AnyParams::Afsmc(_) => "Afsmc",
    }
}

/// A violated condition of Theorem 2 on one joint (a warning that the certificate does not
/// hold, not a refusal).
#[pyclass(frozen, module = "uwml._uwml")]
#[derive(Clone)]
pub struct Finding {
    /// Identifier: A17, a<1/beta0, alpha0>5^0.25, beta0>1, k10>0, P>0, B>0 or Q>0.
    #[pyo3(get)]
    pub condition: String,
    /// Joint 1–3.
    #[pyo3(get)]
    pub joint: u8,
    /// The numbers that show the violation.
    #[pyo3(get)]
    pub detail: String,
}

#[pymethods]
impl Finding {
    fn __str__(&self) -> String {
        self.detail.clone()
    }
    fn __repr__(&self) -> String {
        format!(
            "Finding(condition={:?}, joint={}, detail={:?})",
            self.condition, self.joint, self.detail
        )
    }
}

/// Check the sufficient conditions of Theorem 2 (A17, 24–29, 35) on every joint; returns the
/// violated ones (empty when all hold). Only ASTSMC-ESO has these conditions: other parameter
/// sets (or controllers) give an empty list.
#[pyfunction]
fn validate_gains(params: &Bound<'_, PyAny>) -> PyResult<Vec<Finding>> {
    let p = match any_params(params)? {
        AnyParams::AstSmcEso(p) => p,
        _ => return Ok(Vec::new()),
    };
    Ok(core_ctl::validate_gains(&p)
        .iter()
        .map(|f| Finding {
            condition: f.condition.id().to_string(),
            joint: f.joint,
            detail: f.to_string(),
        })
        .collect())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<AstSmcEsoParams>()?;
    m.add_class::<SmcEsoParams>()?;
    m.add_class::<SmcParams>()?;
    m.add_class::<AfsmcParams>()?;
    m.add_class::<AstSmcEso>()?;
    m.add_class::<SmcEso>()?;
    m.add_class::<Smc>()?;
    m.add_class::<Afsmc>()?;
    m.add_class::<Finding>()?;
    m.add_function(wrap_pyfunction!(validate_gains, m)?)?;
    m.add_function(wrap_pyfunction!(_params_from_dict, m)?)?;
    Ok(())
}
