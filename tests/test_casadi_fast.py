"""BufferedFunction: the buffered call path gives what a plain CasADi Function call gives."""

from __future__ import annotations

import shutil

import casadi as ca
import numpy as np
import pytest

from nlpik.compiled.buffered import BufferedFunction
from nlpik.figure import humanoid
from nlpik.kinematics import kinematics


def direct(fn: ca.Function, *args) -> list[np.ndarray]:
    """The reference: a plain Function call with DM conversion, densified."""
    out = fn.call([ca.DM(a) for a in args])
    return [np.array(ca.densify(o)) for o in out]


@pytest.fixture
def dense_fn() -> ca.Function:
    # a non-square matrix input and outputs, so row- vs column-major mix-ups show
    x = ca.SX.sym("x", 2, 3)
    y = ca.SX.sym("y")
    v = ca.SX.sym("v", 3)
    return ca.Function(
        "dense",
        [x, y, v],
        [ca.mtimes(x, v) * y, ca.sin(x.T) + y, ca.sum1(ca.sum2(x * x))],
        ["x", "y", "v"],
        ["xv", "sinxT", "sumsq"],
    )


@pytest.fixture
def sparse_fn() -> ca.Function:
    x = ca.SX.sym("x", 4)
    M = ca.SX(5, 3)
    M[0, 0] = x[0] * x[1]
    M[4, 2] = ca.exp(x[2])
    M[2, 1] = x[3] - x[0]
    M[3, 0] = ca.cos(x[1])
    diag_jac = ca.jacobian(ca.sin(x) * x, x)  # structurally diagonal
    return ca.Function(
        "sparse", [x], [M, diag_jac, ca.SX(2, 2), x[0] + 1], ["x"], ["M", "D", "Z", "s"]
    )


def test_dense_outputs_equal_direct_call(dense_fn):
    rng = np.random.default_rng(0)
    b = BufferedFunction(dense_fn)
    for _ in range(5):
        args = rng.normal(size=(2, 3)), float(rng.normal()), rng.normal(size=3)
        out = b(*args)
        ref = direct(dense_fn, *args)
        assert [o.shape for o in out] == [(2, 1), (3, 2), (1, 1)]
        for o, r in zip(out, ref, strict=True):
            np.testing.assert_allclose(o, r, rtol=1e-15, atol=0)
        np.testing.assert_allclose(out[0].ravel(), args[0] @ args[2] * args[1], rtol=1e-13)
        np.testing.assert_allclose(out[1], np.sin(args[0].T) + args[1], rtol=1e-13)


def test_sparse_outputs_equal_direct_call_with_zeros_outside_the_pattern(sparse_fn):
    assert not sparse_fn.sparsity_out(0).is_dense() and not sparse_fn.sparsity_out(1).is_dense()
    assert sparse_fn.nnz_out(2) == 0
    rng = np.random.default_rng(1)
    b = BufferedFunction(sparse_fn)
    for _ in range(5):
        x = rng.normal(size=4)
        out = b(x)
        ref = direct(sparse_fn, x)
        assert [o.shape for o in out] == [(5, 3), (4, 4), (2, 2), (1, 1)]
        for o, r in zip(out, ref, strict=True):
            np.testing.assert_array_equal(o, r)
        expected = np.zeros((5, 3))
        expected[0, 0], expected[4, 2], expected[2, 1], expected[3, 0] = (
            x[0] * x[1],
            np.exp(x[2]),
            x[3] - x[0],
            np.cos(x[1]),
        )
        np.testing.assert_allclose(out[0], expected, rtol=1e-15)
        np.testing.assert_allclose(out[1], np.diag(np.cos(x) * x + np.sin(x)), rtol=1e-13)


def test_repeated_calls_overwrite_buffers_with_the_new_results(dense_fn, sparse_fn):
    rng = np.random.default_rng(2)
    bd, bs = BufferedFunction(dense_fn), BufferedFunction(sparse_fn)
    args1 = rng.normal(size=(2, 3)), 0.5, rng.normal(size=3)
    args2 = rng.normal(size=(2, 3)), -2.0, rng.normal(size=3)
    first = bd(*args1)
    kept = [o.copy() for o in first]
    second = bd(*args2)
    # the returned arrays are views of the buffers: the next call overwrites them (documented)
    for a, b in zip(first, second, strict=True):
        assert np.shares_memory(a, b)
    for o, r in zip(second, direct(dense_fn, *args2), strict=True):
        np.testing.assert_allclose(o, r, rtol=1e-15)
    for o, r in zip(kept, direct(dense_fn, *args1), strict=True):  # a copy keeps the first result
        np.testing.assert_allclose(o, r, rtol=1e-15)
    # the sparse path refills the same dense array; nothing from an earlier call lingers
    x1, x2 = rng.normal(size=4), rng.normal(size=4)
    M1 = bs(x1)[0].copy()
    M2 = bs(x2)[0]
    np.testing.assert_array_equal(M2, direct(sparse_fn, x2)[0])
    assert not np.allclose(M1, M2)


def test_independent_buffers_of_one_function_do_not_interfere(dense_fn):
    a, b = BufferedFunction(dense_fn), BufferedFunction(dense_fn)
    xa, xb = (np.ones((2, 3)), 1.0, np.ones(3)), (np.full((2, 3), 2.0), 3.0, np.arange(3.0))
    ra = a(*xa)
    rb = b(*xb)
    np.testing.assert_allclose(ra[0], direct(dense_fn, *xa)[0])
    np.testing.assert_allclose(rb[0], direct(dense_fn, *xb)[0])


def test_inputs_accept_lists_scalars_and_column_vectors(dense_fn):
    b = BufferedFunction(dense_fn)
    x = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
    out = b(x, np.float64(2.0), np.array([[1.0], [0.0], [-1.0]]))
    np.testing.assert_allclose(out[0].ravel(), [2 * (1 - 3), 2 * (4 - 6)])


def test_mx_function_is_buffered_too():
    x = ca.MX.sym("x", 3)
    f = ca.Function("mx", [x], [ca.sin(x) * 2, ca.dot(x, x)])
    b = BufferedFunction(f)
    v = np.array([0.1, -2.0, 3.0])
    out = b(v)
    np.testing.assert_allclose(out[0].ravel(), 2 * np.sin(v), rtol=1e-15)
    np.testing.assert_allclose(out[1], [[v @ v]], rtol=1e-15)


def test_buffered_fk_equals_kinematics_sites():
    fig = humanoid()
    kin = kinematics(fig)
    b = BufferedFunction(kin.sites_fn)
    for q in fig.random_q(3, n=3):
        P, R = b(q)
        Pk, Rk = kin.sites(q)
        np.testing.assert_allclose(P.T, Pk, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(
            R.reshape(3, -1, 3).transpose(1, 0, 2), Rk, rtol=1e-15, atol=1e-15
        )


def test_wrong_number_of_arguments_raises_instead_of_reusing_old_inputs(dense_fn):
    b = BufferedFunction(dense_fn)
    with pytest.raises(TypeError, match=r"dense takes 3 inputs \['x', 'y', 'v'\]; got 2"):
        b(np.ones((2, 3)), 1.0)


def test_sparse_input_is_rejected():
    x = ca.SX.sym("x", ca.Sparsity.diag(3))
    f = ca.Function("sp_in", [x], [ca.sum1(ca.sum2(x))])
    with pytest.raises(ValueError, match="input 0 of sp_in is sparse"):
        BufferedFunction(f)(np.eye(3))


@pytest.mark.skipif(
    shutil.which("gcc") is None and shutil.which("cc") is None, reason="needs a C compiler"
)
def test_jit_compiled_buffered_function_equals_direct_call(sparse_fn):
    b = BufferedFunction(sparse_fn, jit=True)
    assert b.fn.name() == "sparse_jit"
    x = np.array([0.3, -1.2, 0.8, 2.0])
    for o, r in zip(b(x), direct(sparse_fn, x), strict=True):
        np.testing.assert_allclose(o, r, rtol=1e-14, atol=1e-15)
