"""The low-overhead step variants: `step_into(out, ...)` writing into a caller's
float64 array and `step_tuple(...)` returning a tuple, against `step()` on every controller.

Both must give exactly the torques of `step()` (same core call), accept the same inputs (the fast
cases — float64 arrays, tuples, lists — and anything else through the generic conversion),
raise the same errors naming the argument, and leave the controller untouched when `out` is
unusable. No timing here (benchmarks: bench/python/)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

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
    forms: dict[str, Callable[[list[float]], Any]] = {
        "array": np.array,
        "tuple": tuple,
        "list": list,
    }
    conv = forms[form]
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
        ctrl.step_into([0.0, 0.0, 0.0], *args)  # type: ignore[arg-type]  # the refusal under test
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


# --- the direct-read fast path (crates/uwml_py/src/stepargs.rs) against the generic path -----
# The fast path reads exact tuples/lists and exact float64 (3,) ndarrays itself; everything else
# goes through numpy.asarray. Both must give the same numbers, and the fast path must never
# accept what the generic path would refuse (or refuse with another message).


class _Sub(np.ndarray):
    """An ndarray subclass: not an exact ndarray, so the generic (checked) path."""


def _unaligned(v: np.ndarray) -> np.ndarray:
    buf = np.zeros(3 * 8 + 1, dtype=np.uint8)
    a = np.frombuffer(buf.data, dtype=np.float64, count=3, offset=1)
    assert not a.flags.aligned and a.flags.writeable
    a[...] = v
    return a


LAYOUTS = {
    "reversed": lambda v: v[::-1].copy()[::-1],  # negative stride
    "broadcast": lambda v: np.broadcast_to(np.float64(v[1]), (3,)),  # stride 0, read-only
    "unaligned": _unaligned,
    "big-endian": lambda v: v.astype(">f8"),
    "subclass": lambda v: v.copy().view(_Sub),
    "fortran-2d-row": lambda v: np.asfortranarray(v.reshape(1, 3))[0],
    "int-list": lambda v: [int(round(x * 10)) for x in v],
    "float-subclass-tuple": lambda v: tuple(type("F", (float,), {})(x) for x in v),
    "__float__-objects": lambda v: tuple(
        type("N", (), {"__float__": lambda s, x=x: float(x)})() for x in v
    ),
    "bool-array": lambda v: v > 0,
}


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_every_array_layout_reads_the_same_values(layout: str) -> None:
    convert = LAYOUTS[layout]
    ref_ctrl, a, b, c = uwml.SmcEso(), uwml.SmcEso(), uwml.SmcEso(), uwml.SmcEso()
    out = np.empty(3)
    for k in range(4):
        conv = [convert(v) for v in _inputs(k)]
        # what numpy makes of each argument is the reference
        plain = [np.array(np.asarray(v, dtype=np.float64)) for v in conv]
        ref = ref_ctrl.step(*plain)
        np.testing.assert_array_equal(a.step(*conv), ref)
        b.step_into(out, *conv)
        np.testing.assert_array_equal(out, ref)
        np.testing.assert_array_equal(np.array(c.step_tuple(*conv)), ref)


def test_a_list_changed_by_float_conversion_is_an_error_not_a_crash() -> None:
    class Shrinks(int):  # an int: the fast path converts it (float(x)), running this code
        owner: list

        def __float__(self) -> float:
            self.owner.clear()
            return 1.0

    ctrl = uwml.AstSmcEso()
    lst: list = [0.0, 0.0, 0.0]
    lst[0] = Shrinks(1)
    lst[0].owner = lst
    with pytest.raises(ValueError, match=r"^q: expected shape \(3,\)"):
        ctrl.step_tuple(lst, DQ, Q_REF, DQ_REF, DDQ_REF)
    assert lst == []  # the conversion did run and shrink the list under the reader


@pytest.mark.parametrize("method", ["step", "step_tuple", "step_into"])
def test_refused_forms_give_the_generic_messages(method: str) -> None:
    ctrl = uwml.AstSmcEso()
    call = getattr(ctrl, method)
    pre = (np.empty(3),) if method == "step_into" else ()
    good = [Q, DQ, Q_REF, DQ_REF, DDQ_REF]
    cases = [
        (np.zeros((1, 3)), r"^dq: expected shape \(3,\), got shape \(1, 3\)$"),
        (np.zeros(4), r"^dq: expected shape \(3,\), got shape \(4,\)$"),
        (np.float64(1.0), r"^dq: expected shape \(3,\), got a scalar"),
        ((0.0, 0.0, 0.0, 0.0), r"^dq: expected shape \(3,\), got shape \(4,\)$"),
        ([0.0, float("nan"), 0.0], r"^dq\[1\] = NaN is not finite"),
        (np.array([0.0, 0.0, -np.inf]), r"^dq\[2\] = -inf is not finite"),
        (np.array([1.0, np.nan, 0.0], dtype=">f8"), r"^dq\[1\] = NaN is not finite"),
        ("abc", r"^dq: expected an array-like of floats"),
        # float(np.array([1.0])) works, numpy.asarray refuses the ragged tuple: refused
        ((np.array([1.0]), 0.0, 0.0), r"^dq: expected an array-like of floats"),
    ]
    for bad, msg in cases:
        args = list(good)
        args[1] = bad
        with pytest.raises(ValueError, match=msg):
            call(*pre, *args)
    # none of the refused calls moved the controller
    np.testing.assert_array_equal(ctrl.step(*good), uwml.AstSmcEso().step(*good))


def test_every_bad_out_is_refused_before_the_step() -> None:
    ctrl, ref = uwml.AstSmcEso(), uwml.AstSmcEso()
    args = _inputs(0)
    bad_type = [
        np.empty(3, dtype=np.float32),
        np.empty(3, dtype=">f8"),
        np.empty((1, 3)),
        np.empty(()),
        (0.0, 0.0, 0.0),
        None,
    ]
    for out in bad_type:
        with pytest.raises(
            TypeError, match=r"^out: expected a float64 numpy array of shape \(3,\)"
        ):
            ctrl.step_into(out, *args)  # type: ignore[arg-type]  # the refusal under test
    for out in (np.empty(2), np.empty(0)):
        with pytest.raises(ValueError, match=r"^out: expected shape \(3,\)"):
            ctrl.step_into(out, *args)
    read_only = np.empty(3)
    read_only.flags.writeable = False
    for out in (np.broadcast_to(np.float64(0.0), (3,)), read_only):
        with pytest.raises(ValueError, match="^out: not writeable"):
            ctrl.step_into(out, *args)
    # a refused out leaves it untouched, and a bad input with a good out leaves out untouched
    out = np.full(3, 7.0)
    with pytest.raises(ValueError, match="ddq_ref"):
        ctrl.step_into(out, *args[:4], [0.0, np.nan, 0.0])  # type: ignore[call-arg]  # 5 inputs: args[:4] is a list
    np.testing.assert_array_equal(out, 7.0)
    # none of it advanced the controller
    for k in range(3):
        np.testing.assert_array_equal(ctrl.step(*_inputs(k)), ref.step(*_inputs(k)))


@pytest.mark.parametrize(
    "make_out", [_unaligned, lambda v: np.empty(3).view(_Sub), lambda v: np.empty(6)[::-2]]
)
def test_out_of_any_writeable_float64_layout_receives_the_torque(make_out) -> None:
    ctrl, ref = uwml.Afsmc(), uwml.Afsmc()
    out = make_out(np.zeros(3))
    for k in range(3):
        ctrl.step_into(out, *_inputs(k))
        np.testing.assert_array_equal(np.asarray(out), ref.step(*_inputs(k)))


def test_the_fast_path_keeps_reference_counts() -> None:
    """The direct reads take and drop references by hand: every argument and item must end with
    the count it started with (a leak or a double release shows here, long before a crash)."""
    import sys

    class Num:
        def __init__(self, x: float) -> None:
            self.x = x

        def __float__(self) -> float:
            return self.x

    # exact floats, a float subclass and a (non-cached: CPython caches -5..256) int on the fast
    # path; objects with __float__ on the generic path. Values within the step's input bounds
    # (docs/control.md), so every call runs the step.
    nums = [0.1, np.float64(0.2), -7]
    others = [Num(0.1), Num(0.2), Num(0.3)]
    tup, lst, arr, out = tuple(nums), list(nums), np.array([0.1, 0.2, 0.3]), np.empty(3)
    slow = tuple(others)
    objs = [*nums, *others, tup, lst, arr, out, slow]
    before = [sys.getrefcount(o) for o in objs]
    ctrl = uwml.AstSmcEso()
    for _ in range(200):
        ctrl.step_tuple(tup, lst, arr, tup, lst)
        ctrl.step_into(out, arr, tup, lst, arr, tup)
        ctrl.step(lst, arr, tup, lst, slow)  # type: ignore[arg-type]  # objects with __float__, on purpose
    assert [sys.getrefcount(o) for o in objs] == before


strided = st.sampled_from(["plain", "reversed", "unaligned", "every-other", "list", "tuple"])


def _layout(kind: str, v: tuple[float, float, float]):
    a = np.array(v)
    return {
        "plain": lambda: a,
        "reversed": lambda: a[::-1].copy()[::-1],
        "unaligned": lambda: _unaligned(a),
        "every-other": lambda: np.repeat(a, 2)[::2],
        "list": lambda: list(v),
        "tuple": lambda: tuple(v),
    }[kind]()


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.tuples(vec, vec, vec, vec, vec), st.lists(strided, min_size=6, max_size=6)),
        min_size=1,
        max_size=6,
    )
)
def test_property_any_layout_gives_the_torque_of_plain_arrays(seq) -> None:
    ref, a, b = uwml.AstSmcEso(), uwml.AstSmcEso(), uwml.AstSmcEso()
    for args, kinds in seq:
        expected = ref.step(*(np.array(v) for v in args))
        conv = [_layout(k, v) for k, v in zip(kinds[:5], args, strict=True)]
        out = (
            _layout(kinds[5], (0.0, 0.0, 0.0)) if kinds[5] not in ("list", "tuple") else np.empty(3)
        )
        a.step_into(out, *conv)
        np.testing.assert_array_equal(np.asarray(out), expected)
        np.testing.assert_array_equal(np.array(b.step_tuple(*conv)), expected)
