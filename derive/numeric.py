"""SymPy expressions as vectorised NumPy functions, fast to build for large expressions.

``sympy.lambdify(..., cse=True)`` spends much of its time on two things that a
numeric evaluation does not need: the canonical ordering of the common
subexpressions, and the printer sorting the terms of every sum. Here the CSE
keeps the order in which it meets the subexpressions and runs no
preprocessing optimizations, and the printer keeps each sum's stored order.
For the verifier's counterexample search (V_dot - bound at n = 6, ~2,000
operations) that made building the function cost 0.27-0.53 s against 0.11 s
here, and evaluating it is as fast (measured on this project's 2-core machine
for the Theorem 2 erratum c_constant). The arithmetic is the same; results
agree to rounding (the order of floating-point additions may differ).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import sympy as sp
from sympy.printing.numpy import NumPyPrinter

__all__ = ["numpy_function"]


def _cse(exprs):
    # Common subexpressions in the order they are met, no preprocessing optimizations.
    return sp.cse(exprs, order="none", optimizations=None)


def numpy_function(symbols: Sequence[sp.Symbol], exprs: Sequence[sp.Expr]) -> Callable:
    """A NumPy function of ``symbols`` returning ``exprs`` (as ``sympy.lambdify`` would).

    Parameters
    ----------
    symbols : sequence of Symbol
        The arguments, in order (each a float or an array; arrays broadcast).
    exprs : Expr or list of Expr

    Returns
    -------
    callable

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> f = numpy_function([x, y], [x * y + sp.sqrt(x * y), sp.Abs(y - 3)])
    >>> [float(v) for v in f(4.0, 1.0)]
    [6.0, 2.0]
    """
    # The settings lambdify gives its own NumPy printer, and terms printed in their stored order.
    printer = NumPyPrinter({"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": True,
                            "user_functions": {}, "order": "none"})
    return sp.lambdify(list(symbols), exprs, modules="numpy", printer=printer, cse=_cse)
