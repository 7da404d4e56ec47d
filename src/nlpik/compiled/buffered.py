"""The fast call path for CasADi Functions: ``Function.buffer()`` with preallocated numpy arrays.

Calling a small Function with DM conversion costs tens of microseconds; through a buffer with
numpy arrays bound once it costs about a microsecond (DESIGN.md).  Back ends use this in their
inner loops.  ``experiments/overhead`` measures what this wrapper adds over the bare buffer.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class BufferedFunction:
    """A CasADi Function bound to preallocated numpy inputs and outputs.

    ``__call__(*args)`` copies each argument into its input buffer (dense, column-major) and
    returns the output arrays, shaped like the Function's (dense) outputs.  The returned arrays
    are overwritten by the next call: copy them to keep them.

    The lower level, for hot loops that want no per-call copying or reshaping:

    - ``inputs[i]``: the flat input buffer of input ``i`` (its ``nnz_in(i)`` entries, column-major);
      write into it (``bf.inputs[0][:] = x``) to set the next evaluation's input.
    - ``nz_out[i]``: the flat buffer the Function writes output ``i``'s nonzeros into.
    - ``eval()``: evaluate on the current ``inputs`` into ``nz_out`` (the bare buffer evaluation).
    - ``outputs()``: the outputs after ``eval()``, shaped and dense as ``__call__`` returns them.
    """

    def __init__(self, fn: ca.Function, jit: bool = False) -> None:
        if jit:
            fn = _jit(fn)
        self.fn = fn
        n_in, n_out = fn.n_in(), fn.n_out()
        self.inputs: list[np.ndarray] = [np.zeros(fn.nnz_in(i)) for i in range(n_in)]
        self.nz_out: list[np.ndarray] = [np.zeros(fn.nnz_out(i)) for i in range(n_out)]
        self._buf, self.eval = fn.buffer()
        for i, a in enumerate(self.inputs):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self.nz_out):
            self._buf.set_res(i, memoryview(a))
        # Per input: (buffer, length for the fast path or -1).  The fast path takes a dense vector
        # input (n×1 or 1×n, n > 1) given as a sequence of length n, copied without ravel().
        self._in_spec = []
        for i, a in enumerate(self.inputs):
            sp = fn.sparsity_in(i)
            vector = sp.is_dense() and min(sp.size1(), sp.size2()) == 1 and a.size > 1
            self._in_spec.append((a, a.size if vector else -1))
        self._n_in = n_in
        # Dense outputs are views of their buffers, shaped once; sparse ones are scattered per call.
        self._views: list[np.ndarray] = []
        self._scatter: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        for i, nz in enumerate(self.nz_out):
            sp = fn.sparsity_out(i)
            shape = (sp.size1(), sp.size2())
            if sp.is_dense():
                self._views.append(nz.reshape(shape, order="F"))
            else:
                dense = np.zeros(shape)
                rows, cols = np.array(sp.row(), dtype=int), np.array(sp.get_col(), dtype=int)
                self._scatter.append((dense, rows, cols, nz))
                self._views.append(dense)

    def __call__(self, *args) -> list[np.ndarray]:
        """The outputs at ``args`` (one per input), shaped and dense."""
        if len(args) != self._n_in:
            # a missing argument would silently reuse the previous call's input
            raise TypeError(
                f"{self.fn.name()} takes {self._n_in} inputs {self.fn.name_in()}; got {len(args)}"
            )
        try:
            for (buf, n), a in zip(self._in_spec, args, strict=True):
                if len(a) != n:
                    raise ValueError
                buf[...] = a  # an (n, 1) array does not broadcast into (n,): ValueError
        except (TypeError, ValueError):  # scalars have no len(); column vectors, matrices
            for i, a in enumerate(args):
                self._set(i, a)
        self.eval()
        if self._scatter:
            return self.outputs()
        return self._views[:]

    def outputs(self) -> list[np.ndarray]:
        """The outputs of the last evaluation, dense and shaped like the Function's outputs."""
        for dense, rows, cols, nz in self._scatter:
            dense[rows, cols] = nz
        return self._views[:]

    def _set(self, i: int, a) -> None:
        """Copy ``a`` into input ``i``'s buffer (column-major), checking sparsity and size."""
        fn = self.fn
        sp = fn.sparsity_in(i)
        if not sp.is_dense():
            raise ValueError(
                f"input {i} of {fn.name()} is sparse; BufferedFunction needs dense inputs"
            )
        flat = np.ravel(np.asarray(a, dtype=float), order="F")
        buf = self.inputs[i]
        if flat.size != buf.size:
            raise ValueError(
                f"input {i} ({fn.name_in(i)!r}) of {fn.name()} takes {buf.size} values "
                f"({sp.size1()}×{sp.size2()}); got {flat.size} (shape {np.shape(a)})"
            )
        buf[:] = flat


def function_options(jit: bool) -> dict:
    """CasADi Function (or nlpsol) options: JIT compilation through the system C compiler
    (``compiler='shell'``, ``-O2``) when ``jit``, else none.  The one place they are written."""
    if not jit:
        return {}
    return {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"], "verbose": False}}


def _jit(fn: ca.Function) -> ca.Function:
    """JIT-compile ``fn`` through the system C compiler."""
    ins = fn.sx_in() if fn.is_a("SXFunction") else fn.mx_in()
    return ca.Function(
        fn.name() + "_jit", ins, fn.call(ins), fn.name_in(), fn.name_out(), function_options(True)
    )
