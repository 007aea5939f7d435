"""Declarations of generated functions: named, unit-labelled inputs and outputs.

A :class:`FunctionSpec` is SymPy in, SymPy out; :mod:`auvrac.derive.generate`
turns a :class:`Bundle` of them into C source and a manifest. The model
functions (issue: code generation) and the closed loops (controllers) are
declared through the same two classes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from auvrac.core.bundle_names import c_name

__all__ = ["Port", "Let", "FunctionSpec", "Bundle", "c_name"]


@dataclass(frozen=True)
class Port:
    """One named input or output of a generated function.

    Attributes
    ----------
    name : str
    expr : sympy.Matrix
        For an input, a column of distinct symbols; for an output, the
        expressions (any shape).
    unit : str
        Units, one per element where they differ (``"m, m, m, rad, rad, rad"``).
    description : str
    """

    name: str
    expr: sp.Matrix
    unit: str
    description: str

    @property
    def shape(self) -> tuple[int, int]:
        """Rows and columns."""
        return tuple(self.expr.shape)


@dataclass(frozen=True)
class Let:
    """Bind new symbols to a value inside a function, evaluated in order.

    Exactly one of ``value``, ``solve`` and ``allocate`` is given: ``symbols =
    value``; ``symbols = A^-1 b`` for ``solve = (A, b)``, which the generated
    code computes by a linear solve instead of a symbolic inverse; or ``symbols
    = f*``, the solution of the box-constrained least-squares problem of
    :mod:`auvrac.derive.active_set` for ``allocate = (B_s, t_s, lo, hi)``,
    which the generated code computes by a fixed number of active-set passes
    (the thrust allocation).

    Attributes
    ----------
    symbols : sympy.Matrix
        Column of fresh symbols, usable by later lets and the outputs.
    value : sympy.Matrix, optional
    solve : tuple of sympy.Matrix, optional
        (A, b) with A square.
    allocate : tuple of sympy.Matrix, optional
        (B_s (6, m), t_s (6, 1), lo (m, 1), hi (m, 1)), scaled units.
    """

    symbols: sp.Matrix
    value: sp.Matrix | None = None
    solve: tuple[sp.Matrix, sp.Matrix] | None = None
    allocate: tuple[sp.Matrix, sp.Matrix, sp.Matrix, sp.Matrix] | None = None

    def __post_init__(self) -> None:
        if sum(v is not None for v in (self.value, self.solve, self.allocate)) != 1:
            raise ValueError("a Let takes exactly one of value=, solve= and allocate=")

    @property
    def kind(self) -> str:
        """``"value"``, ``"solve"`` or ``"allocate"``."""
        return "value" if self.value is not None else "solve" if self.solve is not None else "allocate"

    @property
    def operands(self) -> tuple:
        """The matrices the let's symbols are computed from."""
        return (self.value,) if self.value is not None else tuple(self.solve or self.allocate)

    def with_operands(self, transform) -> Let:
        """The same let with ``transform`` applied to each operand matrix."""
        new = tuple(transform(m) for m in self.operands)
        return Let(self.symbols, **{self.kind: new[0] if self.kind == "value" else new})


@dataclass(frozen=True)
class FunctionSpec:
    """A function to generate.

    Attributes
    ----------
    name : str
        C symbol, ``{vehicle}_{quantity}``.
    inputs, outputs : tuple of Port
    description : str
    lets : tuple of Let
        Intermediate bindings, evaluated in order before the outputs.
    jacobian : bool
        Also generate ``jac_<name>`` (CVODES needs it for a right-hand side).
    forward : bool
        Also generate ``fwd1_<name>`` (forward sensitivities).
    dae : bool
        Inputs and outputs follow CasADi's DAE signature
        (t, x, z, p, u) -> (ode, alg, quad, zero).
    integrator_jacobian : bool
        Also generate ``jacF``, d ode / d x with its sparsity, the function CasADi's
        CVODES interface asks the DAE for by that name (only one per library).
    at_outputs : bool
        Evaluated at output times only, not by the integrator (a closed loop's outputs,
        diagnostics, Lyapunov function): compiled in a unit of its own, sharing one compiled allocation
        (derive/generate.py UNITS).
    """

    name: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    description: str
    lets: tuple[Let, ...] = ()
    jacobian: bool = False
    forward: bool = False
    dae: bool = False
    integrator_jacobian: bool = False
    at_outputs: bool = False

    def lambdify(self):
        """A NumPy evaluation of this spec straight from SymPy (the reference for tests).

        Returns
        -------
        callable
            ``f(*inputs) -> list of ndarray``, inputs as flat arrays in port
            order; lets are evaluated in order, ``solve`` lets with
            ``numpy.linalg.solve``. Each let is compiled once and shared by every
            spec that has the same Let (the closed loop's functions share theirs).
        """
        import numpy as np

        input_symbols = [s for port in self.inputs for s in port.expr]
        steps = [_lambdified_let(let) for let in self.lets]
        free = sorted(set().union(*[port.expr.free_symbols for port in self.outputs]), key=str)
        outputs = sp.lambdify(free, [port.expr for port in self.outputs], "numpy", cse=True, dummify=True)

        def evaluate(*inputs):
            values = dict(zip(input_symbols, (float(v) for arr in inputs for v in np.ravel(arr)), strict=True))
            for let, (kind, f, args) in zip(self.lets, steps, strict=True):
                out = f(*[values[a] for a in args])
                if kind == "value":
                    new = np.ravel(np.array(out, dtype=float))
                elif kind == "solve":
                    A, b = out
                    new = np.linalg.solve(np.array(A, dtype=float), np.ravel(np.array(b, dtype=float)))
                else:
                    new = _bvls_allocation(*(np.array(o, dtype=float) for o in out))
                values.update(zip(let.symbols, new, strict=True))
            return [np.array(o, dtype=float).reshape(port.shape)
                    for o, port in zip(outputs(*[values[a] for a in free]), self.outputs, strict=True)]

        return evaluate


_LET_CACHE: dict[int, tuple] = {}


def _lambdified_let(let: Let) -> tuple:
    """(kind, function, argument symbols) of a let, compiled once per Let object."""
    key = id(let)
    hit = _LET_CACHE.get(key)
    if hit is not None and hit[0] is let:
        return hit[1]
    exprs = let.value if let.value is not None else list(let.operands)
    free = sorted(set().union(*[sp.sympify(e).free_symbols for e in
                                (exprs if isinstance(exprs, list) else [exprs])]), key=str)
    f = sp.lambdify(free, exprs, "numpy", cse=True, dummify=True)
    entry = (let.kind, f, free)
    _LET_CACHE[key] = (let, entry)
    return entry


def _bvls_allocation(Bs, t, lo, hi):
    """The allocation problem of :mod:`~auvrac.derive.active_set` by SciPy's BVLS (tests' reference)."""
    import numpy as np
    from scipy.optimize import lsq_linear

    from .active_set import EPS

    m = Bs.shape[1]
    A = np.vstack([Bs, np.sqrt(EPS) * np.eye(m)])
    b = np.concatenate([np.ravel(t), np.zeros(m)])
    return lsq_linear(A, b, bounds=(np.ravel(lo), np.ravel(hi)), method="bvls", tol=1e-15).x


@dataclass(frozen=True)
class Bundle:
    """Functions compiled into one library, with what their code depends on.

    Attributes
    ----------
    name : str
        Library name, a C identifier (``nps_auv2_model``).
    functions : tuple of FunctionSpec
    parameter_vectors : dict
        Input name -> list of ``{"name", "unit", "description"}`` giving the
        order of a vector of named scalars (e.g. ``p`` of the plant); each
        becomes a :class:`~auvrac.core.layout.Layout` of one block per name.
    structure : dict
        What the bundle was generated from (vehicle structure, controller);
        the runtime refuses the code when this no longer matches.
    layouts : dict of str to Layout
        Named layouts of vectors with blocks (the closed loop's x, p, s, u, ...).
    metadata : dict
        What the runtime needs to know of the bundle besides its layouts (a law's
        estimates, dead zones, ...), written into the manifest.
    single_file : bool
        The C file must compile as it is, one translation unit without guards (an exported
        law, built by the vehicle's own tools). Otherwise the code is split into units that
        compile at once (derive/generate.py UNITS).
    """

    name: str
    functions: tuple[FunctionSpec, ...]
    parameter_vectors: dict[str, list[dict]] = field(default_factory=dict)
    structure: dict = field(default_factory=dict)
    layouts: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    single_file: bool = False

    def all_layouts(self) -> dict:
        """Every layout of the bundle: the named-scalar vectors' and :attr:`layouts`."""
        from auvrac.core.layout import Block, Layout

        out = {}
        for vector, table in self.parameter_vectors.items():
            blocks = tuple(Block(e["name"], k, (), "vector", e["unit"], e["description"], (e["name"],))
                           for k, e in enumerate(table))
            out[vector] = Layout(vector, blocks)
        out.update(self.layouts)
        return out
