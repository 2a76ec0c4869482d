"""The low-overhead step variants (issue 9): `step_into(out, ...)` writing into a caller's
float64 array and `step_tuple(...)` returning a tuple, against `step()` on every controller.

Both must give exactly the torques of `step()` (same core call), accept the same inputs (the fast
cases — float64 arrays, tuples, lists — and anything else through the generic conversion),
raise the same errors naming the argument, and leave the controller untouched when `out` is
unusable. No timing here (benchmarks: bench/python/)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uwml

CONTROLLERS = [uwml.AstSmcEso, uwml.SmcEso, uwml.Smc, uwml.Afsmc]

Q = np.array([0.2942, 0.3670, -0.2803])
DQ = np.array([0.01, 0.12, -0.05])
Q_REF = Q + 1e-4
DQ_REF = DQ + 1e-3
DDQ_REF = np.array([0.3, -0.2, 0.4])


def _inputs(k: int) -> tuple[np.ndarray, ...]:
    """A short deterministic sequence of states around the reference (integrators move)."""
    s = np.sin(0.7 * k + np.arange(3))
    return (Q + 1e-3 * s, DQ - 1e-2 * s, Q_REF, DQ_REF, DDQ_REF)


@pytest.mark.parametrize("cls", CONTROLLERS)
def test_step_into_and_step_tuple_equal_step(cls) -> None:
    a, b, c = cls(), cls(), cls()
    out = np.full(3, np.nan)
    for k in range(200):
        args = _inputs(k)
        ref = a.step(*args)
        assert b.step_into(out, *args) is None
        tup = c.step_tuple(*(tuple(float(x) for x in v) for v in args))
        assert isinstance(tup, tuple) and len(tup) == 3 and all(type(x) is float for x in tup)
        np.testing.assert_array_equal(out, ref)
        np.testing.assert_array_equal(np.array(tup), ref)


@pytest.mark.parametrize(
    "convert",
    [
        lambda v: v,  # float64 array
        lambda v: tuple(float(x) for x in v),
        lambda v: [float(x) for x in v],
        lambda v: np.repeat(v, 2)[::2],  # strided view
        lambda v: v.astype(np.float32),  # other dtype: generic conversion
        lambda v: tuple(np.float64(x) for x in v),  # numpy scalars in a tuple
    ],
    ids=["f64", "tuple", "list", "strided", "f32", "np-scalars"],
)
def test_inputs_of_every_form_give_the_same_torque(convert) -> None:
    ref_ctrl, ctrl = uwml.AstSmcEso(), uwml.AstSmcEso()
    out = np.empty(3)
    for k in range(5):
        args = _inputs(k)
        conv = [convert(v) for v in args]
        # the values as numpy sees them (float32 inputs are rounded first)
        ref = ref_ctrl.step(*(np.asarray(v, dtype=np.float64) for v in conv))
        ctrl.step_into(out, *conv)
        np.testing.assert_array_equal(out, ref)
    # integer inputs are numbers too
    assert uwml.Smc().step_tuple((0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0)) == tuple(
        uwml.Smc().step([0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0])
    )


@pytest.mark.parametrize("method", ["step", "step_tuple", "step_into"])
@pytest.mark.parametrize("form", ["array", "tuple", "list"])
def test_bad_inputs_name_the_argument(method: str, form: str) -> None:
    ctrl = uwml.AstSmcEso()
    conv = {"array": np.array, "tuple": tuple, "list": list}[form]
    args = [conv([float(x) for x in v]) for v in (Q, DQ, Q_REF, DQ_REF, DDQ_REF)]
    call = getattr(ctrl, method)
    pre = (np.empty(3),) if method == "step_into" else ()
    bad = list(args)
    bad[3] = conv([0.0, float("nan"), 0.0])
    with pytest.raises(ValueError, match=r"dq_ref\[1\]"):
        call(*pre, *bad)
    bad = list(args)
    bad[0] = conv([0.0, 0.0])
    with pytest.raises(ValueError, match=r"q: expected shape \(3,\)"):
        call(*pre, *bad)
    bad = list(args)
    bad[4] = conv([0.0, float("inf"), 0.0]) if form != "array" else np.array([0.0, 0.0, np.inf])
    with pytest.raises(ValueError, match=r"ddq_ref\["):
        call(*pre, *bad)
    bad = list(args)
    bad[2] = ("a", "b", "c")
    with pytest.raises(ValueError, match="q_ref"):
        call(*pre, *bad)
    # a refused step moves nothing: the next good step equals a fresh controller's first step
    np.testing.assert_array_equal(ctrl.step(*args), uwml.AstSmcEso().step(*args))


def test_bad_out_is_refused_before_the_step() -> None:
    ctrl, ref = uwml.AstSmcEso(), uwml.AstSmcEso()
    args = _inputs(0)
    with pytest.raises(TypeError, match="out"):
        ctrl.step_into(np.empty(3, dtype=np.int64), *args)
    with pytest.raises(TypeError, match="out"):
        ctrl.step_into([0.0, 0.0, 0.0], *args)
    with pytest.raises(ValueError, match=r"out: expected shape \(3,\)"):
        ctrl.step_into(np.empty(4), *args)
    ro = np.empty(3)
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="out"):
        ctrl.step_into(ro, *args)
    # none of these advanced the controller
    for k in range(3):
        np.testing.assert_array_equal(ctrl.step(*_inputs(k)), ref.step(*_inputs(k)))


def test_out_may_be_a_strided_view_and_may_alias_an_input() -> None:
    ctrl, ref = uwml.SmcEso(), uwml.SmcEso()
    buf = np.zeros(6)
    ctrl.step_into(buf[::2], *_inputs(0))
    np.testing.assert_array_equal(buf[::2], ref.step(*_inputs(0)))
    assert np.all(buf[1::2] == 0.0)
    # out is also the ddq_ref input: inputs are read before the torque is written
    a, b = uwml.Smc(), uwml.Smc()
    args = list(_inputs(1))
    shared = args[4].copy()
    expected = b.step(*args)
    a.step_into(shared, args[0], args[1], args[2], args[3], shared)
    np.testing.assert_array_equal(shared, expected)


finite = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)
vec = st.tuples(finite, finite, finite)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(vec, vec, vec, vec, vec), min_size=1, max_size=8))
def test_property_variants_agree_with_step(seq) -> None:
    a, b, c = uwml.AstSmcEso(), uwml.AstSmcEso(), uwml.AstSmcEso()
    out = np.empty(3)
    for args in seq:
        ref = a.step(*(np.array(v) for v in args))
        b.step_into(out, *args)
        tup = c.step_tuple(*args)
        np.testing.assert_array_equal(out, ref)
        np.testing.assert_array_equal(np.array(tup), ref)
