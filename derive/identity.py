"""Decide that an expression with Euclidean norms is identically zero, whatever its size.

Normal form: every square root sqrt(q) becomes a symbol a with the relation
a^2 = q (a norm of a vector of independent variables is not a rational
function of them, so this is the only relation), every other non-rational
atom (exponentials, dead-zone switches) a free symbol; the expression is
then a rational function of the variables and the atoms, brought to one
fraction, and its numerator reduced modulo a^2 = q to be at most linear in
each a. The expression is zero exactly when every coefficient of the
reduced numerator is zero. Equivalent rewritings (one common denominator,
norms squared or not, terms regrouped) have the same normal form.

Two ways to compute it:

- :func:`normal_form`, symbolically: exact, for small expressions (the
  verifier uses it at n = 1 and 2);
- :func:`is_zero_by_evaluation`, at random integer points of every variable
  but the norm atoms, in exact rational arithmetic: the reduced numerator
  then has rational coefficients; if the symbolic one is not zero, a point
  makes it vanish with probability at most deg / N (Schwartz-Zippel), N =
  2^62 here, and independent points multiply these probabilities. Its cost
  grows with the expression's size, not with the size of its expansion.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import sympy as sp

__all__ = ["NormAtoms", "norm_atoms", "normal_form", "is_zero_by_evaluation", "EVALUATION_RANGE", "powers_as_exp",
           "exact_numbers"]

#: Random integers for the evaluation are drawn from [-R, R] (or [1, R] for positive symbols).
EVALUATION_RANGE = 2**62


@dataclass(frozen=True)
class NormAtoms:
    """The square roots of an expression as symbols, with their squares.

    Attributes
    ----------
    expr : Expr
        The expression with each square root (and each other non-rational atom) replaced.
    roots : dict of Symbol to Expr
        a -> q for a = sqrt(q).
    scaled : dict of Symbol to tuple of (Symbol, Expr)
        Roots found proportional to another one: a2 -> (a1, c) with a2 = c a1.
    free : dict of Symbol to Expr
        Symbols standing for other atoms (exp, Piecewise, ...), free in the normal form.
    """

    expr: sp.Expr
    roots: dict
    scaled: dict
    free: dict


def _ratio(q2: sp.Expr, q1: sp.Expr) -> sp.Expr | None:
    """c^2 with q2 = c^2 q1 and c^2 a positive constant, if so."""
    r = sp.cancel(sp.expand(q2) / sp.expand(q1))
    if r.free_symbols or not r.is_positive:
        return None
    return r


def powers_as_exp(expr: sp.Expr) -> sp.Expr:
    """``expr`` with every power of a symbolic exponent written a^x = exp(x log a), and every
    exponential of a sum split, exp(x + y) = exp(x) exp(y): one form for 2^(-t/T) and
    exp(-t log(2)/T), and for exp(-sigma t + log(delta)) and delta exp(-sigma t).

    Parameters
    ----------
    expr : Expr
    """
    expr = sp.sympify(expr)
    if not expr.has(sp.Pow, sp.exp):
        return expr

    def symbolic_power(e):
        return e.is_Pow and not e.exp.is_number and not isinstance(e, sp.exp) and e.base is not sp.E

    expr = expr.replace(symbolic_power, lambda e: sp.exp(e.exp * sp.log(e.base)))
    expr = expr.replace(lambda e: e.is_Pow and e.base is sp.E, lambda e: sp.exp(e.exp))
    return expr.replace(lambda e: isinstance(e, sp.exp),
                        lambda e: sp.Mul(*[sp.exp(a) for a in sp.Add.make_args(sp.expand_log(sp.expand(e.args[0]),
                                                                                               force=False))]))


def exact_numbers(expr: sp.Expr) -> sp.Expr:
    """``expr`` with every Float the exact rational of its binary value (0.3 K stays 0.3 K, exactly).

    Parameters
    ----------
    expr : sp.Expr
    """
    expr = sp.sympify(expr)
    floats = expr.atoms(sp.Float)
    return expr.xreplace({f: sp.Rational(float(f)) if f.is_finite else f for f in floats}) if floats else expr


def _root_atoms(expr: sp.Expr) -> tuple[dict, dict, dict]:
    """(roots, scaled, replace): each sqrt(q) and |x| of ``expr`` as a symbol a (a^2 = q), or a constant
    multiple of an earlier one."""
    roots: dict = {}
    scaled: dict = {}
    replace: dict = {}
    pows = sorted((p for p in expr.atoms(sp.Pow) if p.exp.is_Rational and p.exp.q == 2),
                  key=lambda p: sp.count_ops(p))
    for p in pows:
        base = p.base
        root = sp.sqrt(base)
        if root in replace:
            continue
        found = next(((a, sp.sqrt(r)) for a, q in roots.items() if (r := _ratio(base, q)) is not None), None)
        symbol = sp.Dummy("a", nonnegative=True)
        if found is None:
            roots[symbol] = base
            replace[root] = symbol
        else:
            scaled[symbol] = found
            replace[root] = found[1] * found[0]
    for p in pows:
        if p not in replace:
            replace[p] = replace[sp.sqrt(p.base)] ** p.exp.p  # base^(k/2) = sqrt(base)^k
    # |x| = sqrt(x^2) for real x (SymPy's form of a norm at n = 1): the same atom as sqrt(expand(x^2)),
    # or a constant multiple of it, whichever way the law wrote it.
    for a in sorted(expr.atoms(sp.Abs), key=lambda e: sp.count_ops(e)):
        if a in replace:
            continue
        square = a.args[0] ** 2
        match = next((sp.sqrt(r) * root for root, q in roots.items() if (r := _ratio(square, q)) is not None), None)
        if match is None:
            symbol = sp.Dummy("a", nonnegative=True)
            roots[symbol] = square
            match = symbol
        replace[a] = match
    return roots, scaled, replace


def _free_atoms(out: sp.Expr, free: dict) -> sp.Expr:
    """``out`` with its exponentials and other non-rational atoms as free symbols (recorded in ``free``).

    exp(k x) for rational k are powers of one atom exp(x), so that exp(-x) exp(x) = 1 survives.
    """
    exponentials: list[tuple[sp.Expr, sp.Symbol]] = []
    exp_replace = {}
    for f in sorted(out.atoms(sp.exp), key=lambda e: sp.count_ops(e)):
        arg = f.args[0]
        for base_arg, symbol in exponentials:
            ratio = sp.cancel(arg / base_arg)
            if ratio.is_Rational and ratio != 0:
                exp_replace[f] = symbol ** ratio
                break
        else:
            symbol = sp.Dummy("b", positive=True)
            exponentials.append((arg, symbol))
            free[symbol] = f
            exp_replace[f] = symbol
    out = out.xreplace(exp_replace)
    others = [a for a in out.atoms(sp.Piecewise, sp.sin, sp.cos, sp.log, sp.Max, sp.Min)]
    for atom in sorted(others, key=lambda e: -sp.count_ops(e)):
        if atom in out.atoms(type(atom)):
            symbol = sp.Dummy("b")
            free[symbol] = atom
            out = out.xreplace({atom: symbol})
    return out


def norm_atoms(expr: sp.Expr) -> NormAtoms:
    """Replace the square roots and other non-rational atoms of ``expr`` by symbols.

    Parameters
    ----------
    expr : Expr
    """
    expr = powers_as_exp(exact_numbers(expr))
    roots, scaled, replace = _root_atoms(expr)
    free: dict = {}
    out = _free_atoms(expr.xreplace(replace), free)
    return NormAtoms(out, roots, scaled, free)


def _reduce(poly: sp.Poly, roots: dict, values: dict | None = None) -> dict:
    """Coefficients of the numerator reduced modulo a^2 = q (exponents of each a to 0 or 1)."""
    gens = poly.gens
    reduced: dict = {}
    for monom, coeff in poly.terms():
        key = []
        factor = sp.S.One
        for g, k in zip(gens, monom, strict=True):
            q = roots[g] if values is None else values[g]
            factor *= q ** (k // 2)
            key.append(k % 2)
        key = tuple(key)
        reduced[key] = reduced.get(key, sp.S.Zero) + coeff * factor
    return reduced


def normal_form(expr: sp.Expr) -> tuple[bool, sp.Expr]:
    """Whether ``expr`` is identically zero, decided symbolically; and its reduced numerator.

    Parameters
    ----------
    expr : Expr
        Small enough to expand (the verifier uses it at n <= 2).

    Returns
    -------
    zero : bool
    numerator : Expr
        The reduced numerator, in the norm atoms (0 when zero).
    """
    atoms = norm_atoms(expr)
    num, den = sp.fraction(sp.together(atoms.expr))
    num = sp.expand(num)
    if num == 0:
        return True, sp.S.Zero
    gens = tuple(a for a in atoms.roots if num.has(a))
    if gens:
        reduced = _reduce(sp.Poly(num, *gens), atoms.roots)
        terms = {k: sp.expand(v) for k, v in reduced.items()}
        if all(v == 0 for v in terms.values()):
            return True, sp.S.Zero
        num = sum((v * sp.Mul(*[g**e for g, e in zip(gens, k, strict=True)]) for k, v in terms.items()), sp.S.Zero)
    back = {a: sp.sqrt(q) for a, q in atoms.roots.items()}
    back.update({b: e for b, e in atoms.free.items()})
    back.update({a: c * a0 for a, (a0, c) in atoms.scaled.items()})
    out = num / den
    for _ in range(4):  # atoms may contain atoms
        out = out.xreplace(back)
    return False, out


def _random_value(symbol: sp.Symbol, rng: random.Random) -> sp.Integer:
    if symbol.is_positive:
        return sp.Integer(rng.randint(1, EVALUATION_RANGE))
    if symbol.is_nonnegative:
        return sp.Integer(rng.randint(0, EVALUATION_RANGE))
    if symbol.is_negative:
        return sp.Integer(-rng.randint(1, EVALUATION_RANGE))
    return sp.Integer(rng.randint(-EVALUATION_RANGE, EVALUATION_RANGE))


def is_zero_by_evaluation(expr: sp.Expr, points: int = 3, seed: int = 0) -> tuple[bool, str]:
    """Whether ``expr`` is identically zero, by exact evaluation at random integer points.

    Parameters
    ----------
    expr : Expr
    points : int
        Independent points (each must give zero).
    seed : int

    Returns
    -------
    zero : bool
    detail : str
    """
    atoms = norm_atoms(expr)
    rng = random.Random(seed)
    gens = tuple(atoms.roots)
    variables = sorted((s for s in atoms.expr.free_symbols if s not in atoms.roots), key=lambda s: s.name)
    used = 0
    tries = 0
    while used < points and tries < 4 * points:
        tries += 1
        values = {s: _random_value(s, rng) for s in variables}
        at = atoms.expr.xreplace(values)
        q_at = {a: sp.expand(q.xreplace(values)) for a, q in atoms.roots.items()}
        if any(v == 0 for v in q_at.values()):
            continue
        num, den = sp.fraction(sp.together(at))
        num, den = sp.expand(num), sp.expand(den)
        present = tuple(g for g in gens if num.has(g) or den.has(g))
        if present:
            den_r = _reduce(sp.Poly(den, *present), {}, q_at)
            if all(sp.expand(v) == 0 for v in den_r.values()):
                continue  # a pole at this point: draw another
            num_r = _reduce(sp.Poly(num, *present), {}, q_at) if num != 0 else {}
            nonzero = [k for k, v in num_r.items() if sp.expand(v) != 0]
        else:
            if den == 0:
                continue
            nonzero = [()] if num != 0 else []
        if nonzero:
            return False, f"not zero at a random point (the reduced numerator has {len(nonzero)} non-zero " \
                          "coefficients)"
        used += 1
    if used < points:
        return False, "no regular point found to evaluate at (every draw hit a pole)"
    bound = f"{points} independent random integer points in [-2^62, 2^62]"
    return True, f"zero at {bound} in exact arithmetic (false-accept probability < (deg/2^62)^{points})"
