//! Python bindings of the leg model and the reference trajectories (docs/api.md):
//! `uwml.LegModel`, `uwml.Gait`, `uwml.QuinticMove`. numpy float64 in and out; every bad input
//! is a `ValueError` naming the argument.
use numpy::ndarray::Array3;
use numpy::{PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;

use uwml_core::leg::LegParams;
use uwml_core::traj::{CycloidParams, Gait as CoreGait, JointRef, QuinticMove as CoreQuintic};

use crate::errors::{
    as_f64_array, core_error, mat3, mat3_to_py, rows_to_py, scalar, value_error, vec3, vec3_to_py,
    vec_f64,
};

type Arr1<'py> = Bound<'py, PyArray1<f64>>;
type Arr2<'py> = Bound<'py, PyArray2<f64>>;

/// The rigid-body model of the 3-joint leg (docs/conventions.md, Tables 1–2).
///
/// `LegModel()` is the paper's leg. Joint vectors are float64 arrays of shape (3,) in the order
/// hip yaw, hip pitch, knee pitch [rad]; positions are in the base frame (z up) [m].
#[pyclass(frozen, module = "uwml._uwml")]
#[derive(Clone)]
pub struct LegModel {
    pub params: LegParams,
}

#[pymethods]
impl LegModel {
    /// `LegModel()` is the paper's leg; keywords replace parts of it (e.g. for model-mismatch
    /// studies): `lengths` (3,) [m], `masses` (3,) [kg], `coms` (3, 3) one row per link in
    /// frame {i} [m], `inertias` (3, 3, 3) about the COM in frame {i} [kg·m²], `g` [m/s²].
    /// The result is validated (ValueError naming the field, unit and allowed range).
    #[new]
    #[pyo3(signature = (*, lengths=None, masses=None, coms=None, inertias=None, g=None))]
    fn new(
        lengths: Option<&Bound<'_, PyAny>>,
        masses: Option<&Bound<'_, PyAny>>,
        coms: Option<&Bound<'_, PyAny>>,
        inertias: Option<&Bound<'_, PyAny>>,
        g: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let mut params = LegParams::paper();
        if let Some(v) = lengths {
            params.lengths = vec3("lengths", v)?;
        }
        if let Some(v) = masses {
            let m = vec3("masses", v)?;
            for (link, m) in params.links.iter_mut().zip(m) {
                link.mass = m;
            }
        }
        if let Some(v) = coms {
            let c = mat3("coms", v)?;
            for (link, c) in params.links.iter_mut().zip(c) {
                link.com = c;
            }
        }
        if let Some(v) = inertias {
            let arr = as_f64_array("inertias", v)?;
            let view = arr.as_array();
            if view.shape() != [3, 3, 3] {
                return Err(value_error(format!(
                    "inertias: expected shape (3, 3, 3), got {:?}",
                    view.shape()
                )));
            }
            for (i, link) in params.links.iter_mut().enumerate() {
                for r in 0..3 {
                    for c in 0..3 {
                        let x = view[[i, r, c]];
                        if !x.is_finite() {
                            return Err(value_error(format!(
                                "inertias[{i}, {r}, {c}] = {x} is not finite"
                            )));
                        }
                        link.inertia[r][c] = x;
                    }
                }
            }
        }
        if let Some(v) = g {
            params.gravity = scalar("g", v)?;
        }
        params.validate().map_err(|e| core_error("LegModel", e))?;
        Ok(LegModel { params })
    }

    /// Link lengths (L1, L2, L3) [m].
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        vec3_to_py(py, &self.params.lengths)
    }

    /// Link masses [kg].
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        let l = &self.params.links;
        vec3_to_py(py, &[l[0].mass, l[1].mass, l[2].mass])
    }

    /// Centres of mass (3, 3), one row per link, in frame {i} [m].
    #[getter]
    fn coms<'py>(&self, py: Python<'py>) -> Arr2<'py> {
        let l = &self.params.links;
        mat3_to_py(py, &[l[0].com, l[1].com, l[2].com])
    }

    /// Inertias about the centres of mass (3, 3, 3), `[link, row, col]`, frame {i} [kg·m²].
    #[getter]
    fn inertias<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let l = &self.params.links;
        let a = Array3::from_shape_fn((3, 3, 3), |(i, r, c)| l[i].inertia[r][c]);
        PyArray3::from_owned_array(py, a)
    }

    /// Gravitational acceleration g [m/s²] along −z0.
    #[getter]
    fn g(&self) -> f64 {
        self.params.gravity
    }

    /// Foot position p = FK(q) [m], eq. (1).
    fn fk<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Arr1<'py>> {
        let q = vec3("q", q)?;
        Ok(vec3_to_py(py, &self.params.fk(&q)))
    }

    /// Joint angles q = IK(p) [rad], eq. (2) on the valid branch; ValueError outside the
    /// workspace.
    fn ik<'py>(&self, py: Python<'py>, p: &Bound<'py, PyAny>) -> PyResult<Arr1<'py>> {
        let p = vec3("p", p)?;
        let q = self.params.ik(&p).map_err(|e| core_error("p", e))?;
        Ok(vec3_to_py(py, &q))
    }

    /// Foot Jacobian J(q) = ∂p/∂q (3×3) [m/rad].
    fn jacobian<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Arr2<'py>> {
        let q = vec3("q", q)?;
        Ok(mat3_to_py(py, &self.params.jacobian(&q)))
    }

    /// J̇(q, q̇) q̇ [m/s²], so that p̈ = J q̈ + J̇ q̇.
    fn jacobian_dot_qdot<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
    ) -> PyResult<Arr1<'py>> {
        let (q, dq) = (vec3("q", q)?, vec3("dq", dq)?);
        Ok(vec3_to_py(py, &self.params.jacobian_dot_qdot(&q, &dq)))
    }

    /// Joint-space inertia M(q) (3×3) [kg·m²], symmetric positive definite.
    fn mass_matrix<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Arr2<'py>> {
        let q = vec3("q", q)?;
        Ok(mat3_to_py(py, &self.params.mass_matrix(&q)))
    }

    /// Coriolis/centrifugal matrix C(q, q̇) (3×3) [N·m·s] from the Christoffel symbols
    /// (Ṁ − 2C skew-symmetric).
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
    ) -> PyResult<Arr2<'py>> {
        let (q, dq) = (vec3("q", q)?, vec3("dq", dq)?);
        Ok(mat3_to_py(py, &self.params.coriolis_matrix(&q, &dq)))
    }

    /// C(q, q̇) q̇ [N·m].
    fn coriolis_vector<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
    ) -> PyResult<Arr1<'py>> {
        let (q, dq) = (vec3("q", q)?, vec3("dq", dq)?);
        Ok(vec3_to_py(py, &self.params.coriolis_vector(&q, &dq)))
    }

    /// Gravity torque G(q) [N·m] (G1 ≡ 0).
    fn gravity<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Arr1<'py>> {
        let q = vec3("q", q)?;
        Ok(vec3_to_py(py, &self.params.gravity(&q)))
    }

    /// Inverse dynamics τ = M q̈ + C q̇ + G [N·m] (eq. 3 without disturbances).
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        dq: &Bound<'py, PyAny>,
        ddq: &Bound<'py, PyAny>,
    ) -> PyResult<Arr1<'py>> {
        let (q, dq, ddq) = (vec3("q", q)?, vec3("dq", dq)?, vec3("ddq", ddq)?);
        Ok(vec3_to_py(py, &self.params.inverse_dynamics(&q, &dq, &ddq)))
    }

    /// Pose of D-H frame {i} (i = 0..3): (R_0i (3×3), o_i (3,) [m]).
    fn link_pose<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        i: usize,
    ) -> PyResult<(Arr2<'py>, Arr1<'py>)> {
        let q = vec3("q", q)?;
        if i > 3 {
            return Err(value_error(format!("i: frame index {i} outside 0..=3")));
        }
        let (r, o) = self.params.link_pose(&q, i);
        Ok((mat3_to_py(py, &r), vec3_to_py(py, &o)))
    }

    fn __repr__(&self) -> String {
        let [l1, l2, l3] = self.params.lengths;
        let l = &self.params.links;
        format!(
            "LegModel(lengths=({l1}, {l2}, {l3}) m, masses=({}, {}, {}) kg, g={} m/s²)",
            l[0].mass, l[1].mass, l[2].mass, self.params.gravity
        )
    }
}

fn joint_ref_to_py<'py>(py: Python<'py>, r: &JointRef) -> (Arr1<'py>, Arr1<'py>, Arr1<'py>) {
    (
        vec3_to_py(py, &r.q),
        vec3_to_py(py, &r.dq),
        vec3_to_py(py, &r.ddq),
    )
}

type Rows3 = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<[f64; 3]>);

fn rows3_to_py<'py>(py: Python<'py>, r: &Rows3) -> (Arr2<'py>, Arr2<'py>, Arr2<'py>) {
    (
        rows_to_py(py, &r.0),
        rows_to_py(py, &r.1),
        rows_to_py(py, &r.2),
    )
}

/// The reference gait (docs/scenarios.md): the cycloidal foot path of eq. (37) with the (t − Tm) fix,
/// mapped to joint space by IK with analytic rates. Periodic in t.
///
/// `Gait()` is the paper's path: s0 = 0.4 m, h0 = 0.2 m, period = 8 s, t_m = 4 s,
/// z0 = −0.61 m, y0 = L2 = 0.66 m. Any keyword changes one value; the path is checked to be
/// reachable (ValueError otherwise).
#[pyclass(frozen, module = "uwml._uwml")]
#[derive(Clone)]
pub struct Gait {
    pub gait: CoreGait,
}

#[pymethods]
impl Gait {
    #[new]
    #[pyo3(signature = (*, s0=None, h0=None, period=None, t_m=None, z0=None, y0=None))]
    fn new(
        s0: Option<f64>,
        h0: Option<f64>,
        period: Option<f64>,
        t_m: Option<f64>,
        z0: Option<f64>,
        y0: Option<f64>,
    ) -> PyResult<Self> {
        let d = CycloidParams::paper();
        let path = CycloidParams {
            s0: s0.unwrap_or(d.s0),
            h0: h0.unwrap_or(d.h0),
            period: period.unwrap_or(d.period),
            t_m: t_m.unwrap_or(d.t_m),
            z0: z0.unwrap_or(d.z0),
            y0: y0.unwrap_or(d.y0),
        };
        let gait = CoreGait::new(LegParams::paper(), path).map_err(|e| core_error("Gait", e))?;
        Ok(Gait { gait })
    }

    /// Step length S0 [m].
    #[getter]
    fn s0(&self) -> f64 {
        self.gait.path.s0
    }
    /// Step height H0 [m].
    #[getter]
    fn h0(&self) -> f64 {
        self.gait.path.h0
    }
    /// Period T [s].
    #[getter]
    fn period(&self) -> f64 {
        self.gait.path.period
    }
    /// Swing duration Tm [s].
    #[getter]
    fn t_m(&self) -> f64 {
        self.gait.path.t_m
    }
    /// Ground height z0 [m].
    #[getter]
    fn z0(&self) -> f64 {
        self.gait.path.z0
    }
    /// Lateral foot coordinate y [m].
    #[getter]
    fn y0(&self) -> f64 {
        self.gait.path.y0
    }
    /// The leg that follows the path.
    #[getter]
    fn leg(&self) -> LegModel {
        LegModel {
            params: self.gait.leg,
        }
    }

    /// Foot state at t [s]: (p [m], v [m/s], a [m/s²]), each shape (3,).
    fn foot<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Arr1<'py>, Arr1<'py>, Arr1<'py>)> {
        let t = scalar("t", t)?;
        let f = self.gait.foot(t);
        Ok((
            vec3_to_py(py, &f.p),
            vec3_to_py(py, &f.v),
            vec3_to_py(py, &f.a),
        ))
    }

    /// Joint reference at t [s]: (q_ref [rad], dq_ref [rad/s], ddq_ref [rad/s²]), each (3,).
    fn joint_ref<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Arr1<'py>, Arr1<'py>, Arr1<'py>)> {
        let t = scalar("t", t)?;
        let r = self.gait.joint_ref(t).map_err(|e| core_error("t", e))?;
        Ok(joint_ref_to_py(py, &r))
    }

    /// Joint references at the times `t` (shape (n,)) [s]: (q, dq, ddq), each shape (n, 3).
    /// Computed without the GIL.
    fn sample<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr2<'py>)> {
        let ts = vec_f64("t", t)?;
        let gait = self.gait;
        let out: Result<Rows3, (f64, String)> = py.detach(move || {
            let mut r: Rows3 = (
                Vec::with_capacity(ts.len()),
                Vec::with_capacity(ts.len()),
                Vec::with_capacity(ts.len()),
            );
            for &t in &ts {
                let j = gait.joint_ref(t).map_err(|e| (t, e.to_string()))?;
                r.0.push(j.q);
                r.1.push(j.dq);
                r.2.push(j.ddq);
            }
            Ok(r)
        });
        let rows = out.map_err(|(t, e)| value_error(format!("t: at t = {t} s: {e}")))?;
        Ok(rows3_to_py(py, &rows))
    }

    /// Foot states at the times `t` (shape (n,)) [s]: (p, v, a), each shape (n, 3).
    fn sample_foot<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr2<'py>)> {
        let ts = vec_f64("t", t)?;
        let gait = self.gait;
        let rows: Rows3 = py.detach(move || {
            let mut r: Rows3 = (
                Vec::with_capacity(ts.len()),
                Vec::with_capacity(ts.len()),
                Vec::with_capacity(ts.len()),
            );
            for &t in &ts {
                let f = gait.foot(t);
                r.0.push(f.p);
                r.1.push(f.v);
                r.2.push(f.a);
            }
            r
        });
        Ok(rows3_to_py(py, &rows))
    }

    fn __repr__(&self) -> String {
        let p = &self.gait.path;
        format!(
            "Gait(s0={} m, h0={} m, period={} s, t_m={} s, z0={} m, y0={} m)",
            p.s0, p.h0, p.period, p.t_m, p.z0, p.y0
        )
    }
}

/// A quintic joint-space move from q0 to q1 in `duration` seconds, at rest at both ends
/// (the approach move of docs/scenarios.md). Outside [0, duration] it holds the end poses.
#[pyclass(frozen, module = "uwml._uwml")]
#[derive(Clone)]
pub struct QuinticMove {
    pub mv: CoreQuintic,
}

#[pymethods]
impl QuinticMove {
    #[new]
    fn new(
        q0: &Bound<'_, PyAny>,
        q1: &Bound<'_, PyAny>,
        duration: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let (a, b) = (vec3("q0", q0)?, vec3("q1", q1)?);
        let d = scalar("duration", duration)?;
        let mv = CoreQuintic::new(a, b, d).map_err(|e| core_error("QuinticMove", e))?;
        Ok(QuinticMove { mv })
    }

    /// Start pose [rad].
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        vec3_to_py(py, &self.mv.start())
    }
    /// End pose [rad].
    #[getter]
    fn end<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        vec3_to_py(py, &self.mv.end())
    }
    /// Duration [s].
    #[getter]
    fn duration(&self) -> f64 {
        self.mv.duration()
    }

    /// Reference at t [s] since the start: (q, dq, ddq), each (3,).
    fn eval<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Arr1<'py>, Arr1<'py>, Arr1<'py>)> {
        let t = scalar("t", t)?;
        Ok(joint_ref_to_py(py, &self.mv.eval(t)))
    }

    /// References at the times `t` (shape (n,)) [s]: (q, dq, ddq), each (n, 3).
    fn sample<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr2<'py>)> {
        let ts = vec_f64("t", t)?;
        let mut r: Rows3 = (
            Vec::with_capacity(ts.len()),
            Vec::with_capacity(ts.len()),
            Vec::with_capacity(ts.len()),
        );
        for &t in &ts {
            let j = self.mv.eval(t);
            r.0.push(j.q);
            r.1.push(j.dq);
            r.2.push(j.ddq);
        }
        Ok(rows3_to_py(py, &r))
    }

    fn __repr__(&self) -> String {
        format!(
            "QuinticMove(q0={:?}, q1={:?}, duration={} s)",
            self.mv.start(),
            self.mv.end(),
            self.mv.duration()
        )
    }
}

/// Register the model classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<LegModel>()?;
    m.add_class::<Gait>()?;
    m.add_class::<QuinticMove>()?;
    Ok(())
}
