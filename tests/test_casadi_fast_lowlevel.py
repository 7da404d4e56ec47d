"""BufferedFunction's lower level (``inputs``, ``eval``, ``nz_out``, ``outputs``) and input checks,
against plain CasADi Function calls."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from nlpik.compiled.buffered import BufferedFunction


def direct(fn: ca.Function, *args) -> list[np.ndarray]:
    """The reference: a plain Function call with DM conversion, densified."""
    return [np.array(ca.densify(o)) for o in fn.call([ca.DM(a) for a in args])]


@pytest.fixture
def vec_fn() -> ca.Function:
    # two vector inputs and a dense and a sparse output, like grad_fn(x, p) and a Jacobian
    x, p = ca.SX.sym("x", 4), ca.SX.sym("p", 3)
    f = ca.sumsqr(x[:3] - p) + x[3] ** 2
    J = ca.jacobian(ca.vertcat(x[0] * p[0], ca.sin(x[2])), x)  # structurally sparse 2×4
    return ca.Function("vec", [x, p], [f, ca.gradient(f, x), J], ["x", "p"], ["f", "g", "J"])


def test_inputs_eval_and_nz_out_equal_a_direct_call(vec_fn):
    b = BufferedFunction(vec_fn)
    rng = np.random.default_rng(0)
    assert [a.shape for a in b.inputs] == [(4,), (3,)]
    assert [a.shape for a in b.nz_out] == [(1,), (4,), (vec_fn.nnz_out(2),)]
    for _ in range(3):
        x, p = rng.normal(size=4), rng.normal(size=3)
        b.inputs[0][:] = x
        b.inputs[1][:] = p
        assert b.eval() is None
        ref = direct(vec_fn, x, p)
        np.testing.assert_allclose(b.nz_out[0], ref[0].ravel(), rtol=1e-15)
        np.testing.assert_allclose(b.nz_out[1], ref[1].ravel(), rtol=1e-15)
        outs = b.outputs()
        assert [o.shape for o in outs] == [(1, 1), (4, 1), (2, 4)]
        for o, r in zip(outs, ref, strict=True):
            np.testing.assert_array_equal(o, r)


def test_call_writes_the_same_input_buffers_and_returns_views_of_nz_out(vec_fn):
    b = BufferedFunction(vec_fn)
    x, p = np.arange(4.0), np.ones(3)
    f, g, _ = b(x, p)
    np.testing.assert_array_equal(b.inputs[0], x)
    np.testing.assert_array_equal(b.inputs[1], p)
    assert np.shares_memory(g, b.nz_out[1]) and np.shares_memory(f, b.nz_out[0])
    b.inputs[1][:] = 0.0  # a hot loop changes one input only; the other stays bound
    b.eval()
    np.testing.assert_allclose(g.ravel(), direct(vec_fn, x, np.zeros(3))[1].ravel(), rtol=1e-15)


def test_returned_list_is_fresh_so_callers_may_change_it(vec_fn):
    b = BufferedFunction(vec_fn)
    out = b(np.ones(4), np.ones(3))
    out.pop()
    assert len(b(np.ones(4), np.ones(3))) == 3


@pytest.mark.parametrize(
    "x",
    [
        np.arange(4.0).reshape(4, 1),
        np.arange(4.0).reshape(1, 4),
        [0.0, 1.0, 2.0, 3.0],
        (0, 1, 2, 3),
        np.arange(4, dtype=np.int64),
        np.arange(8.0)[::2] / 2,
    ],
)
def test_vector_inputs_take_every_vector_form(vec_fn, x):
    b = BufferedFunction(vec_fn)
    p = np.array([0.5, -1.0, 2.0])
    out = b(x, p)
    for o, r in zip(out, direct(vec_fn, np.ravel(np.asarray(x, dtype=float)), p), strict=True):
        np.testing.assert_allclose(o, r, rtol=1e-15)


@pytest.mark.parametrize(
    "x, got",
    [
        (np.ones(3), "got 3"),
        (np.ones(5), "got 5"),
        (1.0, "got 1"),
        (np.ones(1), "got 1"),
        (np.ones((4, 2)), "got 8"),
    ],
)
def test_wrong_size_input_is_an_error_naming_the_input_not_a_broadcast(vec_fn, x, got):
    b = BufferedFunction(vec_fn)
    with pytest.raises(ValueError, match=rf"input 0 \('x'\) of vec takes 4 values \(4×1\); {got}"):
        b(x, np.ones(3))


def test_scalar_and_matrix_inputs_still_go_through():
    x, s = ca.SX.sym("x", 2, 2), ca.SX.sym("s")
    fn = ca.Function("m", [x, s], [x * s, ca.trace(x)])
    b = BufferedFunction(fn)
    X = np.array([[1.0, 2.0], [3.0, 4.0]])
    for scalar in (2.0, np.float64(2.0), np.array(2.0), np.array([2.0]), [[2.0]]):
        out = b(X, scalar)
        np.testing.assert_array_equal(out[0], 2 * X)
        np.testing.assert_array_equal(out[1], [[5.0]])
    np.testing.assert_array_equal(b.inputs[0], X.ravel(order="F"))  # column-major
