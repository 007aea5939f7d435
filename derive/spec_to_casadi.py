"""A FunctionSpec as CasADi functions: inlined, with the allocation shared, and CVODES's jacF.

The in-loop thrust allocation (:mod:`auvrac.derive.active_set`) is most of a
thruster loop's code: about 18k of the 22k instructions of its right-hand
side. Inlined everywhere, it was compiled once per function that needs it
and, through ``casadi.jacobian`` of the whole right-hand side, about three
times over in jacF. This module keeps each allocation a free symbol F while
the spec is translated (:func:`translate`), and then

- :func:`casadi_function` substitutes F = allocate(a) back: the SX function,
  the same expressions as before, for the integrator's right-hand side;
- :func:`shared_function` calls one allocation function from an MX function,
  so that every function of a translation unit (the outputs, the diagnostics)
  shares one compiled copy of it;
- :func:`integrator_jacobian` applies the chain rule through the allocation
  (d ode/dx + d ode/dF dF/da da/dx), with dF/da from one evaluation of the
  allocation and its derivative together, instead of differentiating the
  inlined passes once per seed direction; as MX calls of three SX functions,
  which gcc compiles in half the time of one function of their size.

Measured on the BlueROV2 Heavy thruster loop (2026-12-22, gcc -Og, user seconds):
jacF 59.1k -> 52.8k instructions, its unit 8.8 -> 4.4 s, 148 -> 120 us a call;
the outputs unit 5.8 -> 3.6 s; the library 10.5 -> 6.2 s wall on two cores.

The values are the same as the inlined expressions' (tests/test_in_loop_allocation.py
compares jacF and the outputs with them at states of a saturated run).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from . import active_set
from .functions import FunctionSpec
from .to_casadi import SympyToCasadi

__all__ = ["Allocation", "Translated", "translate", "allocation_function", "casadi_function",
           "shared_function", "integrator_jacobian"]


@dataclass(frozen=True)
class Allocation:
    """One ``allocate`` let, held as a free symbol.

    Attributes
    ----------
    symbol : casadi.SX (m, 1)
        The forces, scaled units; free in :attr:`Translated.outputs` and in later allocations' args.
    args : casadi.SX
        vertcat(vec(B_s), t_s, lo, hi), the allocation's operands (derive/active_set.py eq. 1).
    m : int
        Number of actuators.
    """

    symbol: ca.SX
    args: ca.SX
    m: int


@dataclass(frozen=True)
class Translated:
    """A spec in SX with its allocations left symbolic.

    Attributes
    ----------
    inputs : list of casadi.SX
        One symbol matrix per input port.
    outputs : list of casadi.SX
        One per output port, in terms of the inputs and the allocations' symbols.
    allocations : tuple of Allocation
        In the order of the spec's lets.
    """

    inputs: list
    outputs: list
    allocations: tuple

    @property
    def symbols(self) -> list:
        """The allocations' symbols, in order."""
        return [a.symbol for a in self.allocations]


def translate(spec: FunctionSpec) -> Translated:
    """Translate ``spec``'s inputs, lets and outputs to SX, each allocation a fresh symbol.

    Parameters
    ----------
    spec : FunctionSpec

    Returns
    -------
    Translated
    """
    sx_inputs, symbol_map = [], {}
    for port in spec.inputs:
        sx = ca.SX.sym(port.name, *port.expr.shape)
        sx_inputs.append(sx)
        for k, sym in enumerate(port.expr):
            if sym in symbol_map:
                raise ValueError(f"{spec.name}: symbol {sym} appears in two inputs")
            symbol_map[sym] = sx[k]
    translate_ = SympyToCasadi(symbol_map)
    allocations = []
    for let in spec.lets:
        if let.kind == "value":
            value = translate_.matrix(let.value)
        elif let.kind == "solve":
            A, b = let.solve
            value = ca.solve(translate_.matrix(A), translate_.matrix(b))
        else:
            Bs, t, lo, hi = (translate_.matrix(m) for m in let.allocate)
            value = ca.SX.sym(f"allocation{len(allocations)}", Bs.shape[1])
            allocations.append(Allocation(value, ca.vertcat(ca.vec(Bs), t, lo, hi), Bs.shape[1]))
        bound = {sym: value[k] for k, sym in enumerate(let.symbols)}
        translate_ = SympyToCasadi({**translate_._memo, **bound})
    outputs = [translate_.matrix(port.expr) for port in spec.outputs]
    return Translated(sx_inputs, outputs, tuple(allocations))


def _operands(a: ca.SX, m: int) -> tuple:
    """(B_s, t_s, lo, hi) of an allocation's args vector."""
    return ca.reshape(a[:6 * m], 6, m), a[6 * m:6 * m + 6], a[6 * m + 6:7 * m + 6], a[7 * m + 6:8 * m + 6]


def _allocated(m: int) -> tuple[ca.SX, ca.SX]:
    """(args, f*): a symbolic args vector of m actuators and the allocation's forces in its terms."""
    a = ca.SX.sym("a", 8 * m + 6)
    return a, active_set.allocate(*_operands(a, m), active_set.passes_for(m))


def _operands_function(name: str, tr: Translated, k: int) -> ca.Function:
    """SX function (the spec's inputs, the forces of allocations 0..k-1) -> allocation k's args."""
    return ca.Function(f"{name}_allocation{k}_args", tr.inputs + tr.symbols[:k], [ca.cse(tr.allocations[k].args)])


@functools.cache
def allocation_function(m: int) -> ca.Function:
    """SX function args -> f*, the allocation of m actuators (derive/active_set.py eq. 1).

    Cached: every function of a unit that calls it calls this one object, so the code
    generator writes it once.

    Parameters
    ----------
    m : int
        Number of actuators.
    """
    a, f = _allocated(m)
    return ca.Function(f"allocation{m}", [a], [ca.cse(f)], ["a"], ["f"])


@functools.cache
def _allocation_with_jacobian(m: int, wrt: tuple) -> ca.Function:
    """SX function args -> (f*, d f*/d args[wrt]), from one evaluation of the passes."""
    a, f = _allocated(m)
    return ca.Function(f"allocation{m}_jacobian", [a], ca.cse([f, ca.jacobian(f, a[list(wrt)])]))


def _substituted(tr: Translated, exprs: list, values: list) -> list:
    """``exprs`` with each allocation's symbol replaced by its value (values in input terms)."""
    if not tr.allocations:
        return exprs
    return ca.substitute(exprs, tr.symbols, values)


def _inline_values(tr: Translated) -> list:
    """Each allocation's value in terms of the inputs alone, in order."""
    values = []
    for k, alloc in enumerate(tr.allocations):
        args = ca.substitute([alloc.args], tr.symbols[:k], values)[0] if k else alloc.args
        values.append(allocation_function(alloc.m)(args))
    return values


def casadi_function(spec: FunctionSpec, translated: Translated | None = None) -> ca.Function:
    """``spec`` as an SX ``casadi.Function`` with named inputs and outputs, the allocation inlined.

    Parameters
    ----------
    spec : FunctionSpec
    translated : Translated, optional
        ``translate(spec)``, when the caller has it already.

    Returns
    -------
    casadi.Function
        Outputs pass through ``casadi.cse`` so that repeated subexpressions
        are computed once.
    """
    tr = translated or translate(spec)
    # One CSE over all outputs: per output, it would rebuild (and so duplicate) what they share.
    outputs = ca.cse(_substituted(tr, tr.outputs, _inline_values(tr)))
    return ca.Function(spec.name, tr.inputs, outputs, [p.name for p in spec.inputs], [p.name for p in spec.outputs])


def shared_function(spec: FunctionSpec, translated: Translated | None = None) -> ca.Function:
    """``spec`` with each allocation a call of :func:`allocation_function` (MX), not inlined.

    Parameters
    ----------
    spec : FunctionSpec
    translated : Translated, optional
        ``translate(spec)``, when the caller has it already.

    Returns
    -------
    casadi.Function
        The SX :func:`casadi_function` when the spec has no allocation; otherwise an MX
        function of an SX core (inputs, forces -> outputs), the allocations' operands and
        the shared allocation, with the spec's inputs and outputs.
    """
    tr = translated or translate(spec)
    if not tr.allocations or not ca.depends_on(ca.vertcat(*[ca.vec(o) for o in tr.outputs]), ca.vertcat(*tr.symbols)):
        return casadi_function(spec, tr)
    names_in, names_out = [p.name for p in spec.inputs], [p.name for p in spec.outputs]
    core = ca.Function(f"{spec.name}_core", tr.inputs + tr.symbols, ca.cse(tr.outputs))
    mx_inputs = [ca.MX.sym(name, *sx.shape) for name, sx in zip(names_in, tr.inputs, strict=True)]
    forces = []
    for k, alloc in enumerate(tr.allocations):
        forces.append(allocation_function(alloc.m)(_operands_function(spec.name, tr, k)(*mx_inputs, *forces)))
    outputs = core(*mx_inputs, *forces)
    outputs = [outputs] if isinstance(outputs, ca.MX) else list(outputs)
    return ca.Function(spec.name, mx_inputs, outputs, names_in, names_out)


def integrator_jacobian(spec: FunctionSpec, translated: Translated | None = None) -> ca.Function:
    """``jacF``: d ode / d x of a DAE spec, in the signature CasADi's CVODES interface expects.

    The interface asks its oracle's factory for a function named ``jacF`` with inputs
    (t, x, z, p, u) and outputs (jac_ode_x, jac_alg_x, jac_ode_z, jac_alg_z); an external
    oracle hands it the library's function of that name, so CVODES evaluates only the
    Jacobian it needs, with its true sparsity. Through the allocations it is :func:`_chain_rule`.

    Parameters
    ----------
    spec : FunctionSpec
        A DAE spec (t, x, z, p, u) -> (ode, alg, quad, zero) with no algebraic states.
    translated : Translated, optional
        ``translate(spec)``, when the caller has it already.
    """
    tr = translated or translate(spec)
    nx = tr.inputs[1].numel()
    names = (["t", "x", "z", "p", "u"], ["jac_ode_x", "jac_alg_x", "jac_ode_z", "jac_alg_z"])
    if tr.allocations:
        inputs = [ca.MX.sym(name, *sx.shape) for name, sx in zip(names[0], tr.inputs, strict=True)]
        jac, empty = _chain_rule(spec.name, tr, inputs), ca.MX
    else:
        inputs, empty = tr.inputs, ca.SX
        jac = ca.jacobian(ca.cse(tr.outputs)[0], tr.inputs[1])      # the ode as the DAE function computes it
    return ca.Function("jacF", inputs, [jac, empty(0, nx), empty(nx, 0), empty(0, 0)], *names)


def _chain_rule(name: str, tr: Translated, inputs: list) -> ca.MX:
    """d ode/dx through the allocations F_k(a_k), as MX calls of three SX functions.

    d ode/dx + sum_k d ode/dF_k dF_k/dx, with dF_k/dx = dF_k/da_k (da_k/dx + sum_j<k da_k/dF_j
    dF_j/dx): each allocation's passes are evaluated once with their derivative (only along
    the operands that depend on the state), and the partial derivatives of the ode and of the
    operands come from one function. Three functions of about 20k instructions each, instead
    of one of 53k, compile in about half the time: gcc's register allocation grows faster
    than the function (measured on the BlueROV2 Heavy thruster loop's jacF unit at -Og: 4.4 s
    against 8.5 s).
    """
    x, nx = tr.inputs[1], tr.inputs[1].numel()
    held = [ca.vertcat(x, *tr.symbols[:k]) for k in range(len(tr.allocations))]
    wrt = [[i for i in range(a.args.numel()) if ca.depends_on(a.args[i], held[k])]
           for k, a in enumerate(tr.allocations)]
    forces, dF_da = [], []
    for k, alloc in enumerate(tr.allocations):
        a = _operands_function(name, tr, k)(*inputs, *forces)
        if wrt[k]:
            f, derivative = _allocation_with_jacobian(alloc.m, tuple(wrt[k]))(a)
        else:
            f, derivative = allocation_function(alloc.m)(a), None
        forces.append(f)
        dF_da.append(derivative)
    rows = [ca.cse(tr.outputs)[0]] + [a.args[w] for a, w in zip(tr.allocations, wrt, strict=True)]
    columns = ca.vertcat(x, *tr.symbols)
    partials = ca.Function(f"{name}_partials", tr.inputs + tr.symbols, ca.cse([ca.jacobian(r, columns) for r in rows]))
    P = partials(*inputs, *forces)
    c = [0, nx]
    for alloc in tr.allocations:
        c.append(c[-1] + alloc.m)

    def block(i: int, j: int) -> ca.MX:
        return P[i][:, c[j]:c[j + 1]]

    dF_dx = []
    for k, alloc in enumerate(tr.allocations):
        if dF_da[k] is None:
            dF_dx.append(ca.MX(alloc.m, nx))
            continue
        da_dx = block(k + 1, 0)
        for j in range(k):
            da_dx += ca.mtimes(block(k + 1, j + 1), dF_dx[j])
        dF_dx.append(ca.mtimes(dF_da[k], da_dx))
    jac = block(0, 0)
    for k in range(len(tr.allocations)):
        jac += ca.mtimes(block(0, k + 1), dF_dx[k])
    return jac
