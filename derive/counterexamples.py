"""Search for points where V_dot exceeds the claimed bound, strictly inside the assumptions.

Every point is built from a parametrisation of the assumptions, never
repaired after the fact:

- a declared positive-definite matrix P = A A^T + eps I;
- the true inertia M_eta = B B^T + eps I (positive definite) and
  M_Delta = M_eta - M0, with alpha1 >= ||M_Delta||; M_Delta_dot symmetric
  with alpha2 >= ||M_Delta_dot||, alpha = max(alpha1, alpha2) (a third of
  the points on the bounds, alpha = the spectral norm; the others above the
  Frobenius norm);
- Delta with ||Delta|| <= beta;
- symbols by their assumptions (positive, non-negative: log-normal over
  decades; estimates proven non-negative as such);
- time t = 0 or log-uniform over 10^-3 .. 10^4 s.

- with a projection, Theta_p inside the law's own box theta_c +- theta_r,
  whatever the box's entries are (symbols, numbers, expressions of the law's
  own constants), evaluated at each point.

Local maximisation climbs from the best tenth of the random points: each round
perturbs the parameters (the factors A, B, the vectors) with shrinking steps,
so every trial point satisfies the assumptions too. A point reported as a
counterexample is re-checked: its assumptions numerically (eigenvalues,
norms, the box) and V_dot - bound in 30-digit arithmetic, with V_dot
evaluated anew from the closed loop's definitions (the gradient of V times
the state's rates, eta_dd from the plant M_eta eta_dd = F), not from the
matrix form the search used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from .claims import PlantSymbols, claimed_bound, lyapunov_function
from .controllers import ControllerLaw
from .matrices import declared_matrices
from .numeric import numpy_function
from .signs import Facts
from .vdot import plant_force

__all__ = ["Sampler", "SearchResult", "search", "vdot_from_definitions"]


@dataclass
class SearchResult:
    """Outcome of :func:`search`.

    Attributes
    ----------
    margin : float
        Largest (V_dot - bound) / scale found.
    point : dict or None
        A re-checked counterexample (symbol name -> value), with ``V_dot - bound``.
    contributions : list of (str, float)
        The entries that change V_dot - bound the most at the point (name, effect).
    rechecked : str
        What the re-check found.
    """

    margin: float
    point: dict | None
    contributions: list
    rechecked: str


def _matrices_of(symbols: set) -> list[tuple[sp.Matrix, str]]:
    return declared_matrices(symbols)


class Sampler:
    """Random points of the problem's assumptions (see the module docstring).

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    symbols : list of Symbol
        Every symbol the evaluated expressions need.
    facts : Facts
        Proven signs (estimates).
    """

    def __init__(self, law: ControllerLaw, plant: PlantSymbols, symbols: list, facts: Facts) -> None:
        self.law, self.plant, self.facts = law, plant, facts
        self.symbols = symbols
        plant_symbols = plant.symbols()
        self.declared = sorted(((M, kind) for M, kind in _matrices_of(set(symbols) | set(law.sig.M0.free_symbols))
                                if not (set(M) & plant_symbols)), key=lambda mk: mk[0][0, 0].name)
        # Each scalar's kind, decided once (SymPy's assumption queries cost ~0.1 ms each).
        self.kind = {sym: "positive" if (sym.is_positive or sym in facts.positive) else
                     "nonnegative" if (sym.is_nonnegative or sym in facts.nonnegative) else "real"
                     for sym in symbols}
        # The symbols realize() builds from the parametrisation: never drawn or perturbed as scalars.
        upper = lambda M: {M[i, j] for i in range(M.shape[0]) for j in range(i, M.shape[0])}  # noqa: E731
        derived = set().union(*[upper(M) for M, _ in self.declared], upper(plant.M_Delta), upper(plant.M_Delta_dot))
        derived |= {plant.alpha1, plant.alpha2, plant.alpha, law.sig.t, *plant.Delta, *plant.eta_dd}
        if law.projection is not None:
            derived |= set(plant.Theta)
        self.free = [s for s in symbols if s not in derived]
        self.M0_symbols = sorted(law.sig.M0.free_symbols, key=lambda s: s.name)
        # One function for all of M0 (a lambdify per entry costs ~40 ms each).
        entries = [law.sig.M0[i, j] for i in range(law.sig.n) for j in range(law.sig.n)]
        self.M0_entries = sp.lambdify(self.M0_symbols, entries, "numpy")
        # A structurally diagonal M0 has its diagonal for eigenvalues (no eigvalsh for it).
        self.M0_diagonal = all(law.sig.M0[i, j] == 0 for i in range(law.sig.n) for j in range(law.sig.n) if i != j)
        # The projection's box as the law declares it: centre and half-widths, numbers or expressions.
        if law.projection is not None:
            box = [*law.sig.theta_c, *law.sig.theta_r]
            self.box_symbols = sorted(set().union(*[sp.sympify(b).free_symbols for b in box]), key=lambda s: s.name)
            self.box = sp.lambdify(self.box_symbols, box, "numpy")

    def draw(self, rng: np.random.Generator, N: int) -> dict:
        """Raw parameters of N points."""
        n = self.law.sig.n
        raw = {"declared": [rng.standard_normal((N, M.shape[0], M.shape[0])) * rng.lognormal(0, 1, (N, 1, 1))
                            for M, _ in self.declared],
               "M_eta": rng.standard_normal((N, n, n)) * rng.lognormal(0, 1.5, (N, 1, 1)),
               # Half the points with M_eta close to M0 (a small M_Delta, so small alpha): there the
               # lemmas' remainders are small too and a wrong claim shows.
               "near": np.where(rng.uniform(size=N) < 0.5, 10 ** rng.uniform(-6, -0.5, N), 0.0),
               "M_Delta_dot": rng.standard_normal((N, n, n)) * rng.lognormal(0, 1, (N, 1, 1)),
               # A third of the points on the boundary of the bounds (||M_Delta|| = alpha1, ...), where
               # the lemmas' remainders are smallest and a wrong claim shows first.
               "slack": np.where(rng.uniform(size=(N, 1)) < 0.33, 0.0, rng.uniform(0, 1, (N, 3))),
               "Delta": rng.standard_normal((N, n)),
               "scalars": {}, "t": np.where(rng.uniform(size=N) < 0.1, 0.0, 10 ** rng.uniform(-3, 4, N)),
               # With a projection: Theta_p inside its box (the law's assumption), and for half the
               # points Theta_hat near the box's faces, where the projection acts.
               "box_u": rng.uniform(-1, 1, (N, self.law.sig.p)),
               "box_v": np.where(rng.uniform(size=(N, 1)) < 0.5, rng.uniform(-1.6, 1.6, (N, self.law.sig.p)), np.nan)}
        for s in self.free:
            raw["scalars"][s] = self._scalar(s, rng, N)
        return raw

    def _scalar(self, s: sp.Symbol, rng: np.random.Generator, N: int) -> np.ndarray:
        if self.kind[s] == "positive":
            return rng.lognormal(0, 2, N)
        if self.kind[s] == "nonnegative":
            return np.where(rng.uniform(size=N) < 0.05, 0.0, rng.lognormal(0, 2, N))
        return rng.standard_normal(N) * rng.lognormal(0, 1.5, N)

    def perturb(self, raw: dict, rng: np.random.Generator, scale: float, mask: np.ndarray) -> dict:
        """A nearby copy of ``raw`` (points where ``mask`` is False are unchanged)."""
        idx = np.flatnonzero(mask)

        def jitter(a):                              # noise drawn for the moved points only
            out = a.copy()
            sub = a[idx]
            # relative steps, and absolute ones of 0.01 scale that move entries off zero (one draw for both)
            out[idx] = sub + scale * rng.standard_normal(sub.shape) * (np.abs(sub) + 0.01)
            return out

        out = {"declared": [jitter(a) for a in raw["declared"]], "M_eta": jitter(raw["M_eta"]), "near": raw["near"],
               "M_Delta_dot": jitter(raw["M_Delta_dot"]), "Delta": jitter(raw["Delta"]),
               "slack": np.clip(jitter(raw["slack"]), 0, 1),
               "box_u": np.clip(jitter(raw["box_u"]), -1, 1), "box_v": jitter(raw["box_v"]),
               "t": _scaled(raw["t"], idx, np.exp(scale * rng.standard_normal(idx.size))),
               "scalars": {}}
        names = list(raw["scalars"])
        if names:                                   # all scalars at once: one array, one draw
            stacked = jitter(np.stack([raw["scalars"][s] for s in names], axis=1))
            for k, s in enumerate(names):
                new = stacked[:, k]
                if self.kind[s] == "positive":
                    new = np.abs(new) + 1e-300
                elif self.kind[s] == "nonnegative":
                    new = np.abs(new)
                out["scalars"][s] = new
        return out

    def realize(self, raw: dict) -> dict:
        """Symbol -> values of N points satisfying the assumptions."""
        plant, sig = self.plant, self.law.sig
        n = sig.n
        values = dict(raw["scalars"])
        N = raw["t"].size
        eye = np.eye(n)
        for (M, _), A in zip(self.declared, raw["declared"], strict=True):
            k = M.shape[0]
            P = A @ A.transpose(0, 2, 1) + 0.05 * np.abs(A).mean(axis=(1, 2))[:, None, None] * np.eye(k)
            for i in range(k):
                for j in range(i, k):
                    values[M[i, j]] = P[:, i, j]
        args = [values[s] for s in self.M0_symbols]
        M0 = np.empty((N, n, n))
        for k, entry in enumerate(self.M0_entries(*args)):
            M0[:, k // n, k % n] = np.broadcast_to(np.asarray(entry, dtype=float), (N,))
        B = raw["M_eta"]
        M0s = (M0 + M0.transpose(0, 2, 1)) / 2
        M_eta = B @ B.transpose(0, 2, 1) + 0.05 * np.abs(B).mean(axis=(1, 2))[:, None, None] * eye
        M_Delta = M_eta - M0s
        is_near = raw["near"] > 0
        near, far = np.flatnonzero(is_near), np.flatnonzero(~is_near)
        norm1 = np.empty(N)
        if near.size:                               # ||sym|| = 1, so ||M_Delta|| = near * lambda_min(M0)
            sym = (B[near] + B[near].transpose(0, 2, 1)) / 2
            sym /= np.maximum(np.abs(np.linalg.eigvalsh(sym)).max(axis=1), 1e-300)[:, None, None]
            lam = np.clip((np.diagonal(M0s[near], axis1=1, axis2=2).min(axis=1) if self.M0_diagonal else
                           np.linalg.eigvalsh(M0s[near]).min(axis=1)), 0, None)
            M_Delta[near] = sym * (raw["near"][near] * lam)[:, None, None]
            norm1[near] = raw["near"][near] * lam
        C = raw["M_Delta_dot"]
        M_dot = (C + C.transpose(0, 2, 1)) / 2
        # The bounds alpha1, alpha2 must hold (alpha >= the spectral norm): exactly attained where the
        # slack is 0, else over the Frobenius norm (>= the spectral norm, no eigenvalues needed).
        if far.size:
            norm1[far] = _norm_bound(M_Delta[far], raw["slack"][far, 0] == 0)
        norm2 = _norm_bound(M_dot, raw["slack"][:, 1] == 0)
        alpha1 = norm1 * (1 + raw["slack"][:, 0])
        alpha2 = norm2 * (1 + raw["slack"][:, 1])
        for i in range(n):
            for j in range(i, n):
                values[plant.M_Delta[i, j]] = M_Delta[:, i, j]
                values[plant.M_Delta_dot[i, j]] = M_dot[:, i, j]
        values[plant.alpha1], values[plant.alpha2] = alpha1, alpha2
        values[plant.alpha] = np.maximum(alpha1, alpha2)
        D = raw["Delta"] * values.get(plant.beta, np.ones(N))[:, None] * raw["slack"][:, 2:3] / np.maximum(
            np.linalg.norm(raw["Delta"], axis=1), 1e-300)[:, None]
        for i in range(n):
            values[plant.Delta[i]] = D[:, i]
        values[sig.t] = raw["t"]
        if self.law.projection is not None:         # Theta_p = theta_c + theta_r u, |u| <= 1
            centre, half = self.box_at(values, N)
            for i in range(sig.p):
                c, r = centre[i], half[i]
                values[plant.Theta[i]] = c + r * raw["box_u"][:, i]
                if sig.Theta_hat[i] in values:
                    v = raw["box_v"][:, i]
                    values[sig.Theta_hat[i]] = np.where(np.isnan(v), values[sig.Theta_hat[i]], c + r * v)
        for s in plant.eta_dd:
            values[s] = np.zeros(N)
        return values

    def box_at(self, values: dict, N: int) -> tuple[list, list]:
        """The box's centre and half-widths at the N points (each a length-N array)."""
        p = self.law.sig.p
        out = [np.broadcast_to(np.asarray(v, dtype=float), (N,)) for v in
               self.box(*[values[s] for s in self.box_symbols])]
        return out[:p], out[p:]

    def assumptions_hold(self, values: dict, k: int) -> tuple[bool, str]:
        """Re-check point k against every assumption, numerically; (ok, what failed)."""
        plant, sig = self.plant, self.law.sig
        n = sig.n
        get = lambda s: float(values[s][k])  # noqa: E731
        for M, kind in self.declared:
            A = np.array([[get(M[i, j]) for j in range(M.shape[0])] for i in range(M.shape[0])])
            if np.linalg.eigvalsh(A).min() <= 0:
                return False, f"the declared {kind} matrix {M[0, 0]}... is not"
        M0 = np.array([[float(sig.M0[i, j].xreplace({s: get(s) for s in sig.M0[i, j].free_symbols}))
                        for j in range(n)] for i in range(n)])
        MD = np.array([[get(plant.M_Delta[i, j]) for j in range(n)] for i in range(n)])
        if np.linalg.eigvalsh(M0 + MD).min() <= 0:
            return False, "M_eta = M0 + M_Delta is not positive definite"
        MDd = np.array([[get(plant.M_Delta_dot[i, j]) for j in range(n)] for i in range(n)])
        if np.abs(np.linalg.eigvalsh(MD)).max() > get(plant.alpha1) * (1 + 1e-12):
            return False, "||M_Delta|| > alpha1"
        if np.abs(np.linalg.eigvalsh(MDd)).max() > get(plant.alpha2) * (1 + 1e-12):
            return False, "||M_Delta_dot|| > alpha2"
        if abs(get(plant.alpha) - max(get(plant.alpha1), get(plant.alpha2))) > 1e-12 * get(plant.alpha):
            return False, "alpha != max(alpha1, alpha2)"
        if plant.beta in values and np.linalg.norm([get(s) for s in plant.Delta]) > get(plant.beta) * (1 + 1e-12):
            return False, "||Delta|| > beta"
        if self.law.projection is not None and plant.Theta[0] in values:
            N = next(iter(values.values())).size
            centre, half = self.box_at(values, N)
            for i in range(sig.p):
                c, r = float(centre[i][k]), float(half[i][k])
                if not r > 0:
                    return False, f"the box's half-width {i} is not > 0"
                if abs(get(plant.Theta[i]) - c) > r * (1 + 1e-12):
                    return False, f"Theta_{i} is outside the projection box"
        for s in self.symbols:
            v = get(s)
            if self.kind[s] == "positive" and not v > 0:
                return False, f"{s} is not > 0"
            if self.kind[s] in ("positive", "nonnegative") and not v >= 0:
                return False, f"{s} is not >= 0"
        return True, "every assumption holds at the point"


def search(f_expr: sp.Expr, scale_expr: sp.Expr, law: ControllerLaw, plant: PlantSymbols, facts: Facts,
           points: int, seed: int, climb: int) -> SearchResult:
    """Largest (V_dot - bound)/scale found; a re-checked counterexample if it is > 0.

    Parameters
    ----------
    f_expr : Expr
        V_dot - bound.
    scale_expr : Expr
        A positive scale (sum of the magnitudes of the terms), for the relative margin.
    law : ControllerLaw
    plant : PlantSymbols
    facts : Facts
    points : int
        Random points.
    seed : int
    climb : int
        Rounds of local maximisation.
    """
    box = set()
    if law.projection is not None:
        box = set().union(*[sp.sympify(b).free_symbols for b in (*law.sig.theta_c, *law.sig.theta_r)])
    symbols = sorted(f_expr.free_symbols | scale_expr.free_symbols | set(plant.eta_dd) | {law.sig.t} | box
                     | set(plant.Theta if law.projection is not None else ()), key=lambda s: s.name)
    # One function for both (they share the bound's subexpressions; one CSE pass instead of two).
    fg = numpy_function(symbols, [f_expr, scale_expr])
    f = lambda *args: fg(*args)[0]  # noqa: E731
    sampler = Sampler(law, plant, [s for s in symbols], facts)
    rng = np.random.default_rng(seed)

    def evaluate(raw):
        vals = sampler.realize(raw)
        n = raw["t"].size
        with np.errstate(all="ignore"):
            args = [vals[s] for s in symbols]
            val, sc = (np.asarray(v, dtype=float) * np.ones(n) for v in fg(*args))
        rel = np.where(np.isfinite(val) & np.isfinite(sc), val / (sc + 1e-300), -np.inf)
        return vals, val, rel

    # Explore with `points` random points, then climb from the best tenth: each round perturbs
    # every climber (shrinking steps) and keeps the moves that raise (V_dot - bound)/scale.
    raw = sampler.draw(rng, points)
    _, _, rel = evaluate(raw)
    finite = np.isfinite(rel)
    climbers = max(1, points // 10)
    best = np.argsort(np.where(finite, rel, -np.inf))[::-1][:climbers]
    raw, rel = _take(raw, best), rel[best]
    everyone = np.ones(best.size, bool)
    for it in range(climb):
        trial = sampler.perturb(raw, rng, 0.3 * 0.8**it, everyone)
        _, _, r2 = evaluate(trial)
        better = r2 > rel
        raw = _mix(raw, trial, better)
        rel = np.where(better, r2, rel)
    vals = sampler.realize(raw)
    k = int(np.nanargmax(rel))
    margin = float(rel[k])
    if not margin > 1e-9:
        return SearchResult(margin, None, [], "")
    ok, why = sampler.assumptions_hold(vals, k)
    point = {s: float(vals[s][k]) for s in symbols}
    for s in (plant.alpha1, plant.alpha2, plant.alpha, plant.beta):
        if s in vals:
            point.setdefault(s, float(vals[s][k]))
    exact = vdot_from_definitions(law, plant, point) - bound_at(law, plant, point)
    if not ok or not (exact.is_real and exact > 0):
        return SearchResult(margin, None, [], f"the best point failed the re-check ({why}; V_dot - bound from the "
                            f"closed loop's definitions {exact})")
    contributions = _contributions(f, symbols, {s: point[s] for s in symbols})
    report = {s.name: v for s, v in point.items()}
    report["V_dot - bound"] = float(exact)
    return SearchResult(margin, report, contributions, f"re-checked: {why}; V_dot - bound = {float(exact):.6g} "
                        "in 30-digit arithmetic, V_dot from the closed loop's definitions")


def _norm_bound(A: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """An upper bound on the spectral norm of each symmetric A[k]: the norm itself where ``exact``,
    the Frobenius norm elsewhere."""
    out = np.sqrt((A * A).sum(axis=(1, 2)))
    if exact.any():
        out[exact] = np.abs(np.linalg.eigvalsh(A[exact])).max(axis=1)
    return out


def _take(raw: dict, idx: np.ndarray) -> dict:
    """The points ``idx`` of a batch of raw parameters."""
    return {"declared": [a[idx] for a in raw["declared"]], "M_eta": raw["M_eta"][idx], "near": raw["near"][idx],
            "M_Delta_dot": raw["M_Delta_dot"][idx], "Delta": raw["Delta"][idx], "slack": raw["slack"][idx],
            "t": raw["t"][idx], "box_u": raw["box_u"][idx], "box_v": raw["box_v"][idx],
            "scalars": {s: a[idx] for s, a in raw["scalars"].items()}}


def _scaled(a: np.ndarray, idx: np.ndarray, factor: np.ndarray) -> np.ndarray:
    out = a.copy()
    out[idx] = a[idx] * factor
    return out


def _mix(a: dict, b: dict, take_b: np.ndarray) -> dict:
    def pick(x, y):
        m = take_b.reshape((-1,) + (1,) * (x.ndim - 1))
        return np.where(m, y, x)

    return {"declared": [pick(x, y) for x, y in zip(a["declared"], b["declared"], strict=True)],
            "M_eta": pick(a["M_eta"], b["M_eta"]), "near": pick(a["near"], b["near"]),
            "M_Delta_dot": pick(a["M_Delta_dot"], b["M_Delta_dot"]),
            "Delta": pick(a["Delta"], b["Delta"]), "slack": pick(a["slack"], b["slack"]), "t": pick(a["t"], b["t"]),
            "box_u": pick(a["box_u"], b["box_u"]), "box_v": pick(a["box_v"], b["box_v"]),
            "scalars": {s: pick(a["scalars"][s], b["scalars"][s]) for s in a["scalars"]}}


def _contributions(f, symbols: list, point: dict, top: int = 12) -> list[tuple[str, float]]:
    """How much V_dot - bound changes when each entry is changed by 1 %: the entries that matter."""
    base = np.array([point[s] for s in symbols])
    m = len(symbols)
    X = np.tile(base[:, None], (1, m + 1))
    for i in range(m):
        X[i, i + 1] = base[i] * 1.01 if base[i] != 0 else 1e-2
    with np.errstate(all="ignore"):
        vals = np.asarray(f(*X), dtype=float) * np.ones(m + 1)
    effect = np.abs(vals[1:] - vals[0])
    order = np.argsort(-np.nan_to_num(effect))
    return [(symbols[i].name, float(effect[i])) for i in order[:top] if effect[i] > 0]


def vdot_from_definitions(law: ControllerLaw, plant: PlantSymbols, point: dict, digits: int = 30) -> sp.Float:
    """V_dot at a point from the closed loop's definitions: grad V . (the state's rates).

    The state is (e, e_dot, M_Delta, Theta_hat, alpha_hat, beta_hat); its rates are e_dot,
    eta_des_ddot - eta_dd with M_eta eta_dd = F (the plant, eq. 5 or 20-21, with the law's
    tau_eta), M_Delta_dot and the declared update laws. Nothing here is the matrix form the
    search evaluated: a counterexample is reported only if this value exceeds the bound too.

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    point : dict of Symbol to float
    digits : int
    """
    sig = law.sig
    at = {s: sp.Float(v, digits) for s, v in point.items()}
    value = lambda e: sp.sympify(e).xreplace(at).evalf(digits)  # noqa: E731
    n = sig.n
    M_eta = (sig.M0 + plant.M_Delta).xreplace(at).evalf(digits)
    F = plant_force(law, plant).xreplace(at).evalf(digits)
    eta_dd = M_eta.LUsolve(F)
    rates = {}
    for i in range(n):
        rates[sig.e[i]] = value(sig.e_dot[i])
        rates[sig.e_dot[i]] = value(sig.eta_des_ddot[i]) - eta_dd[i]
        for j in range(i, n):
            rates[plant.M_Delta[i, j]] = value(plant.M_Delta_dot[i, j])
    for k in range(sig.p):
        rates[sig.Theta_hat[k]] = value(law.Theta_hat_dot[k])
    rates[sig.alpha_hat] = value(law.alpha_hat_dot)
    rates[sig.beta_hat] = value(law.beta_hat_dot) if law.uses_beta else sp.S.Zero
    V = lyapunov_function(law, plant)
    return sp.Add(*[value(sp.diff(V, x)) * r for x, r in rates.items() if V.has(x)]).evalf(digits)


def bound_at(law: ControllerLaw, plant: PlantSymbols, point: dict, digits: int = 30) -> sp.Float:
    """The claimed bound at a point, in ``digits`` digits.

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    point : dict of Symbol to float
    digits : int
    """
    at = {s: sp.Float(v, digits) for s, v in point.items()}
    return sp.sympify(claimed_bound(law, plant).bound).xreplace(at).evalf(digits)
