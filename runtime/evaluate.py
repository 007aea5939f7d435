"""Evaluate CasADi functions on NumPy arrays without conversions (CasADi's buffer interface).

Converting a NumPy array to a CasADi DM and back costs about 0.1 us per
entry (measured: 10 ms for the 44 x 2001 states of a 100 s run), more than
the arithmetic. A :class:`Bound` function instead reads and writes NumPy
arrays in place: CasADi's column-major (n, N) is NumPy's C-ordered (N, n),
so every array here is stored transposed.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import casadi as ca
import numpy as np

__all__ = ["Bound", "BatchEvaluator", "mapped", "MAPPED_KEEP"]

#: How many mapped functions :func:`mapped` keeps (the oldest used is dropped first).
MAPPED_KEEP = 64
_MAPPED: OrderedDict = OrderedDict()
_MAPPED_LOCK = threading.Lock()


def mapped(f: ca.Function, n: int, reduce_in: tuple[bool, ...], source: str | None = None) -> ca.Function:
    """``f.map(n, reduce_in, ...)``, made once per ``source`` for runs of the same length.

    Creating a map costs about 10 ms for a closed loop's outputs (measured: 21 ms of a
    Case II run and its metrics, 45 ms, went into the maps of the outputs and the
    diagnostics), more than evaluating it; a campaign's runs of one bundle and one
    length share theirs. Each caller still binds its own buffers (:class:`Bound`).

    Parameters
    ----------
    f : casadi.Function
    n : int
        Number of points.
    reduce_in : tuple of bool
        Inputs shared by every point.
    source : str, optional
        What identifies ``f``'s code (a compiled library's path, named by its content
        hash); None: not kept.
    """
    key = (source, f.name(), n, tuple(reduce_in))
    if source is not None:
        with _MAPPED_LOCK:
            if key in _MAPPED:
                _MAPPED.move_to_end(key)
                return _MAPPED[key]
    m = f.map(n, list(reduce_in), [False] * f.n_out())
    if source is None:
        return m
    with _MAPPED_LOCK:
        _MAPPED[key] = m
        while len(_MAPPED) > MAPPED_KEEP:
            _MAPPED.popitem(last=False)
    return m


class Bound:
    """A CasADi function with its inputs and outputs bound to NumPy arrays.

    Parameters
    ----------
    f : casadi.Function
    outputs : list of str, optional
        The outputs to bind (default all); the others are not computed into anything.

    Attributes
    ----------
    args, res : dict of str to ndarray
        C-ordered arrays of shape (columns, rows) of each input and output
        (a column vector of n is a 1-D array of n).
    """

    def __init__(self, f: ca.Function, outputs: list[str] | None = None) -> None:
        self.f = f
        self.buffer, self._eval = f.buffer()
        self.args: dict[str, np.ndarray] = {}
        self.res: dict[str, np.ndarray] = {}
        for i in range(f.n_in()):
            arr = self._array(f.size1_in(i), f.size2_in(i))
            self.args[f.name_in(i)] = arr
            self.buffer.set_arg(i, memoryview(arr))
        for i in range(f.n_out()):
            name = f.name_out(i)
            if outputs is not None and name not in outputs:
                continue
            arr = self._array(f.size1_out(i), f.size2_out(i))
            self.res[name] = arr
            self.buffer.set_res(i, memoryview(arr))

    @staticmethod
    def _array(rows: int, cols: int) -> np.ndarray:
        return np.zeros(rows) if cols == 1 else np.zeros((cols, rows))

    def set(self, name: str, value: np.ndarray) -> None:
        """Copy ``value`` (CasADi's shape, (rows, cols)) into input ``name``."""
        target = self.args[name]
        value = np.asarray(value, dtype=float)
        if target.ndim == 1:
            target[:] = value.reshape(-1)
        else:
            target[:] = value.T if value.ndim == 2 else value.reshape(target.shape)

    def __call__(self) -> None:
        """Evaluate; raises CasADi's RuntimeError on failure (outputs written so far stay)."""
        self._eval()

    def stats(self) -> dict:
        """The function's statistics of the evaluations so far (cumulative)."""
        return self.buffer.stats()


class BatchEvaluator:
    """A function mapped over N points, some inputs shared by all, evaluated in place.

    Parameters
    ----------
    f : casadi.Function
        The point-wise function.
    n : int
        Number of points.
    shared : set of str
        Inputs that are the same at every point.
    outputs : list of str, optional
        The outputs wanted.
    source : str, optional
        What identifies ``f``'s code, to reuse its map (:func:`mapped`).
    """

    def __init__(self, f: ca.Function, n: int, shared: set[str], outputs: list[str] | None = None,
                 source: str | None = None) -> None:
        self.n = n
        self.point = f
        reduce_in = tuple(f.name_in(i) in shared for i in range(f.n_in()))
        self.bound = Bound(mapped(f, n, reduce_in, source), outputs)

    def __call__(self, **inputs: np.ndarray) -> dict[str, np.ndarray]:
        """Evaluate at every point; inputs in CasADi's shape (rows, N) or (rows,) when shared.

        Returns
        -------
        dict
            Output name -> (rows, N) for column outputs, (N, rows, cols) for matrix outputs.
        """
        for name, value in inputs.items():
            self.bound.set(name, value)
        self.bound()
        out = {}
        f = self.point
        for i in range(f.n_out()):
            name = f.name_out(i)
            if name not in self.bound.res:
                continue
            rows, cols = f.size1_out(i), f.size2_out(i)
            arr = self.bound.res[name]          # C-ordered (N * cols, rows)
            if cols == 1:
                out[name] = arr.reshape(self.n, rows).T.copy()
            else:
                out[name] = arr.reshape(self.n, cols, rows).transpose(0, 2, 1).copy()
        return out
