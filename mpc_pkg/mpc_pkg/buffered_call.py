"""Evaluating a CasADi Function on preallocated numpy arrays (CasADi's FunctionBuffer)."""
from __future__ import annotations

import numpy as np


class BufferedCall:
    """Evaluates a CasADi Function on preallocated numpy arrays (CasADi's FunctionBuffer),
    without converting the vectors to and from DM at every call (most of a plain call's cost).
    Returns its own output arrays: copy what must survive the next call. Raises RuntimeError
    when the function fails, like a plain call (the buffer only raises for the uncompiled
    virtual machine; a compiled function reports its failure as a non-zero return code)."""

    def __init__(self, function) -> None:
        self._name = function.name()
        self._buffer, self._eval = function.buffer()
        self._args = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._res = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        for i, a in enumerate(self._args):
            self._buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buffer.set_res(i, memoryview(r))

    def __call__(self, *args) -> list:
        for dst, src in zip(self._args, args):
            dst[:] = src
        self._eval()
        code = self._buffer.ret()
        if code != 0:
            raise RuntimeError(f'{self._name} returned error code {code}')
        return self._res
