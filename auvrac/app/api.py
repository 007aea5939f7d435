"""The facade: the whole workflow in a few calls, ``from auvrac import ...``.

Nouns (``Vehicle``, ``Scenario``, ``ClosedLoop``, ``Result``, ``Certificate``,
``Linearization`` and the errors, imported lazily by ``auvrac``) and verbs,
each a thin wrapper over the stage that does the work (the vehicle loader,
:mod:`auvrac.derive`, :mod:`auvrac.app.pipeline`, :mod:`auvrac.runtime`), so
that a newcomer needs no module paths::

    import auvrac
    loop = auvrac.closed_loop("case2")           # generated and compiled if stale
    result = auvrac.simulate(loop, duration=20)  # or auvrac.simulate("case2")
    lin = auvrac.linearize("nps-auv2", eta)      # lin.A, lin.B, lin.states, lin.inputs
    cert = auvrac.verify("remark5")              # a Certificate

It is glue: like the command line, it may call both stages.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from auvrac.app.pipeline import GenerationReport
    from auvrac.app.study.run import Reproduction
    from auvrac.core.vehicle import Vehicle
    from auvrac.derive.certificate import Certificate
    from auvrac.derive.model import BodyModel, EarthModel
    from auvrac.derive.regressor import Regressor
    from auvrac.runtime.closed_loop import ClosedLoop
    from auvrac.runtime.result import Result
    from auvrac.runtime.scenario import Scenario

__all__ = ["load_vehicle", "load_scenario", "derive_model", "DerivedModel", "generate", "closed_loop", "simulate",
           "linearize", "Linearization", "verify", "verify_as_printed", "reproduce"]


def load_vehicle(name_or_path: str | os.PathLike) -> Vehicle:
    """Read and validate a vehicle file: a shipped name or a path.

    Parameters
    ----------
    name_or_path : str or path
        ``"nps-auv2"``, ``"bluerov2-heavy"``, ``"remus100"`` or a ``.toml`` file.

    Returns
    -------
    Vehicle
        All values dimensional (SI).

    Examples
    --------
    >>> from auvrac import load_vehicle
    >>> v = load_vehicle("nps-auv2")
    >>> round(v.added_mass["X_udot"], 1)        # primed -7.6e-3 times (rho/2) L^3, kg
    -565.7
    """
    from auvrac.core.vehicle import load_vehicle as _load

    return _load(name_or_path)


def load_scenario(name_or_path: str | os.PathLike) -> Scenario:
    """Read and validate a scenario file: a shipped name or a path.

    Parameters
    ----------
    name_or_path : str or path
        ``"case1-rho1"``, ``"case2"``, ... or a ``.toml`` file.

    Returns
    -------
    Scenario

    Examples
    --------
    >>> from auvrac import load_scenario
    >>> s = load_scenario("case2")
    >>> s.controller.law, s.simulation.duration
    ('remark5', 100.0)
    """
    from auvrac.runtime.scenario import load_scenario as _load

    return _load(name_or_path)


@dataclass(frozen=True)
class DerivedModel:
    """A vehicle's symbolic model (see :mod:`auvrac.derive.model`).

    Attributes
    ----------
    body : BodyModel
        J, M, C, D, g in the body frame.
    earth : EarthModel
        M_eta, C_eta, D_eta, g_eta, H (paper eq. 2, 3).
    regressor : Regressor or None
        H0 and zeta (controller model only).
    """

    body: BodyModel
    earth: EarthModel
    regressor: Regressor | None


def derive_model(vehicle: Vehicle | str | os.PathLike, part: str = "plant") -> DerivedModel:
    """Derive the symbolic 6-DOF model of a vehicle (SymPy).

    Parameters
    ----------
    vehicle : Vehicle or str
        A loaded vehicle, a shipped name or a path.
    part : {"plant", "controller"}
        The plant (every coefficient) or the controller's nominal model (with the regressor).

    Returns
    -------
    DerivedModel

    Examples
    --------
    >>> from auvrac import derive_model
    >>> m = derive_model("remus100", "controller")
    >>> m.regressor.zeta.shape                   # 6 x (adapted parameters)
    (6, 8)
    """
    from auvrac.derive.model import body_model, earth_model
    from auvrac.derive.regressor import regressor

    if isinstance(vehicle, str | os.PathLike):
        vehicle = load_vehicle(vehicle)
    body = body_model(vehicle, part)
    earth = earth_model(body)
    reg = regressor(earth, vehicle.controller.adapted) if part == "controller" else None
    return DerivedModel(body, earth, reg)


def generate(vehicle: Vehicle | str | os.PathLike, law: str | None = None, cache: str | os.PathLike | None = None,
             force: bool = False, out: str | os.PathLike | None = None) -> list[GenerationReport]:
    """Generate and compile a vehicle's model (and the closed loop under ``law``), if stale.

    Parameters
    ----------
    vehicle : Vehicle or str
        A loaded vehicle, a shipped name or a path.
    law : str, optional
        A registered law (:mod:`auvrac.core.laws`) for the closed loop.
    cache : path, optional
        Cache of compiled libraries (default ``$AUVRAC_CACHE`` or the user cache).
    force : bool
        Regenerate and rebuild even when up to date.
    out : path, optional
        Folder for the sources (default the cache's).

    Returns
    -------
    list of GenerationReport

    Examples
    --------
    >>> from auvrac import generate
    >>> [r.bundle for r in generate("remus100")]      # committed sources: at most a compile
    ['remus100_model']
    """
    from auvrac.app.pipeline import ensure_closed_loop, ensure_model

    if isinstance(vehicle, str | os.PathLike):
        vehicle = load_vehicle(vehicle)
    reports = [ensure_model(vehicle, out=out, cache=cache, force=force)]
    if law is not None:
        reports.append(ensure_closed_loop(vehicle, law, out=out, cache=cache, force=force))
    return reports


def closed_loop(scenario: Scenario | str | os.PathLike, cache: str | os.PathLike | None = None) -> ClosedLoop:
    """The scenario's closed loop, its code generated and compiled first if stale; reuse it for many runs.

    Parameters
    ----------
    scenario : Scenario or str
        A loaded scenario, a shipped name or a path.
    cache : path, optional
        Cache of compiled libraries.

    Returns
    -------
    ClosedLoop
        The compiled closed loop with the scenario's numbers; :func:`simulate` runs it.

    Examples
    --------
    >>> from auvrac import closed_loop
    >>> loop = closed_loop("case2")
    >>> loop.bundle.name, loop.K.shape
    ('nps_auv2_remark5', (6, 6))
    """
    from auvrac.app.pipeline import ensure_scenario
    from auvrac.runtime.closed_loop import build_closed_loop

    if isinstance(scenario, str | os.PathLike):
        scenario = load_scenario(scenario)
    ensure_scenario(scenario, cache=cache)
    return build_closed_loop(scenario, cache)


def simulate(loop_or_scenario: ClosedLoop | Scenario | str | os.PathLike, cache: str | os.PathLike | None = None,
             progress: Callable[[float, float], None] | None = None, duration: float | None = None) -> Result:
    """Simulate a closed loop, or a scenario's (generating what is stale first).

    Parameters
    ----------
    loop_or_scenario : ClosedLoop, Scenario or str
        A loop from :func:`closed_loop` (the fastest for many runs), a loaded scenario, a
        shipped name or a path.
    cache : path, optional
        Cache of compiled libraries.
    progress : callable, optional
        ``progress(t_reached, t_end)`` in s.
    duration : float, optional
        Shorten the run to this many seconds.

    Returns
    -------
    Result
        Like solve_ivp's: ``t``, ``y``, ``status``, ``message``, and named signals (``result["e"]``).

    Examples
    --------
    >>> from auvrac import simulate
    >>> r = simulate("case2", duration=5.0)
    >>> r.success, float(r.t[-1])
    (True, 5.0)
    >>> r["e"].shape                              # 6 errors at 101 output times
    (6, 101)
    """
    from auvrac.runtime.closed_loop import ClosedLoop
    from auvrac.runtime.simulate import simulate as _simulate

    if isinstance(loop_or_scenario, ClosedLoop):
        loop = loop_or_scenario
        scenario = loop.scenario if duration is None else loop.scenario.replace_run(duration=duration)
        return _simulate(scenario, cache=cache, progress=progress, closed_loop=loop)
    loop = closed_loop(loop_or_scenario, cache)
    scenario = loop.scenario if duration is None else loop.scenario.replace_run(duration=duration)
    return _simulate(scenario, cache=cache, progress=progress, closed_loop=loop)


@dataclass(frozen=True)
class Linearization:
    """A vehicle's nominal model linearised at a trim point: x_dot = A x + B u, y = C x + D u.

    Attributes
    ----------
    A, B, C, D : ndarray
        (12, 12), (12, 6), (12, 12), (12, 6).
    states : tuple of str
        x = [eta; nu]: ``x``, ``y``, ``z`` (m), ``phi``, ``theta``, ``psi`` (rad), ``u``, ``v``, ``w`` (m/s),
        ``p``, ``q``, ``r`` (rad/s).
    inputs : tuple of str
        u = tau, body frame (``X``, ``Y``, ``Z`` in N, ``K``, ``M``, ``N`` in N m), or the earth-frame
        force v when gravity-compensated.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]

    def __iter__(self) -> Iterator[np.ndarray]:
        """Unpacks as the four matrices: ``A, B, C, D = linearize(...)``."""
        return iter((self.A, self.B, self.C, self.D))

    def as_statespace(self):
        """A ``control.StateSpace`` (python-control must be installed)."""
        from auvrac.runtime.linearize import as_statespace

        return as_statespace(self.A, self.B, self.C, self.D)

    def frequency_response(self, omega_rad_s: np.ndarray | list) -> np.ndarray:
        """H(j omega) = C (j omega I - A)^-1 B + D, shape (k, 12, 6), complex.

        Parameters
        ----------
        omega_rad_s : array (k,)
            Frequencies, rad/s.
        """
        from auvrac.runtime.linearize import frequency_response

        return frequency_response(self.A, self.B, self.C, self.D, np.asarray(omega_rad_s, float))

    def step_response(self, t_s: np.ndarray | list) -> np.ndarray:
        """y(t) after a unit step of each input alone, from the trim: shape (k, 12, 6).

        Parameters
        ----------
        t_s : array (k,)
            Times, s (>= 0).
        """
        from auvrac.runtime.linear_response import step_response

        return step_response(self.A, self.B, self.C, self.D, np.asarray(t_s, float))


def linearize(vehicle: Vehicle | str | os.PathLike, eta: np.ndarray | list, nu: np.ndarray | list | None = None,
              tau: np.ndarray | list | str | None = None, gravity_compensated: bool = False,
              cache: str | os.PathLike | None = None, trim: bool = True) -> Linearization:
    """The vehicle's nominal model linearised at a trim point, x = [eta; nu], u = tau.

    Parameters
    ----------
    vehicle : Vehicle or str
        A loaded vehicle, a shipped name or a path.
    eta : array (6,)
        Trim position and attitude, m and rad.
    nu : array (6,), optional
        Trim body velocities, m/s and rad/s (default 0).
    tau : array (6,) or "hold", optional
        Trim body force, N and N m (default: the restoring forces, hovering); "hold":
        the force that holds ``nu``, e.g. a forward-speed trim ``nu = [u0, 0, 0, 0, 0, 0]``.
    gravity_compensated : bool
        The input is an earth-frame force v with tau = J^T (g_eta + v).
    cache : path, optional
        Cache of compiled libraries.
    trim : bool
        Refuse a point that is not an equilibrium (default; the message gives the
        force that holds ``nu``). False: the Jacobians at any point.

    Returns
    -------
    Linearization
        A, B, C, D with the names of the states and inputs; it unpacks as ``A, B, C, D``, and
        ``.as_statespace()`` makes a ``control.StateSpace`` when python-control is installed.

    Examples
    --------
    >>> import numpy as np
    >>> from auvrac import linearize
    >>> lin = linearize("nps-auv2", np.zeros(6))
    >>> lin.A.shape, lin.B.shape, lin.states[5], lin.inputs[5]
    ((12, 12), (12, 6), 'psi', 'N')
    >>> bool(np.linalg.eigvals(lin.A).real.max() <= 1e-9)       # at rest: damped and neutrally stable
    True
    """
    from auvrac.app.pipeline import ensure_model
    from auvrac.runtime.linearize import linearize as _linearize
    from auvrac.runtime.loader import load_model

    if isinstance(vehicle, str | os.PathLike):
        vehicle = load_vehicle(vehicle)
    ensure_model(vehicle, cache=cache, compile=False)     # linearised on the expression graphs
    model = load_model(vehicle, cache, compiled=False)
    p = model.parameter_vector("p", vehicle.nominal_values())
    A, B, C, D = _linearize(model, p, np.asarray(eta, float), nu, tau, gravity_compensated, trim)
    inputs = ("v_x", "v_y", "v_z", "v_phi", "v_theta", "v_psi") if gravity_compensated else \
        ("X", "Y", "Z", "K", "M", "N")
    return Linearization(A, B, C, D, ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"), inputs)


def verify(law: str | Callable | os.PathLike = "theorem1", points: int = 10_000, seed: int = 0) -> Certificate:
    """Verify a law's Lyapunov claim: a registered name, a ``declare(sig)`` function or a file.

    Parameters
    ----------
    law : str, callable or path
        A registered law (``"remark5"``), a function ``declare(sig) -> ControllerLaw``, or a
        Python file defining ``declare``.
    points : int
        Random points of the counterexample search.
    seed : int
        Of the search.

    Returns
    -------
    Certificate
        ``passed``, the steps (each with the engine that decided it), a counterexample if any.

    Examples
    --------
    >>> from auvrac import verify
    >>> cert = verify("theorem2", points=500)
    >>> cert.passed
    True
    """
    from auvrac.app.verification import verify_file, verify_laws

    if callable(law):
        from auvrac.derive.verifier import verify_declaration

        return verify_declaration(law, points=points, seed=seed)
    if isinstance(law, os.PathLike) or (isinstance(law, str) and law.endswith(".py")):
        return verify_file(Path(law), points=points, seed=seed)
    certificates, _, _ = verify_laws(law, False, points=points, seed=seed)
    return certificates[0]


def verify_as_printed(law: str = "theorem1", points: int = 10_000, seed: int = 0) -> list[Certificate]:
    """A registered law corrected, then each printed erratum of the paper that applies to it.

    Parameters
    ----------
    law : str
        A registered law with errata (``theorem1``, ``theorem2``, ``remark5``).
    points : int
        Random points of the counterexample search.
    seed : int
        Of the search.

    Returns
    -------
    list of Certificate
        The corrected law's first: it must pass, each erratum's must not.

    Examples
    --------
    >>> from auvrac import verify_as_printed
    >>> [c.passed for c in verify_as_printed("theorem1", points=500)]
    [True, False, False, False, False]
    """
    from auvrac.app.verification import verify_laws

    certificates, _, _ = verify_laws(law, True, points=points, seed=seed)
    return certificates


def reproduce(out: str | os.PathLike = "reproduction", cache: str | os.PathLike | None = None,
              duration: float | None = None, verify: bool = True, log: Callable[[str], None] | None = None,
              parts: tuple[str, ...] | None = None) -> Reproduction:
    """Reproduce the paper's simulation study: runs, figures, summary (see :mod:`auvrac.app.study`).

    Parameters
    ----------
    out : path
        Output folder (replaced only if it holds an earlier reproduction).
    cache : path, optional
        Cache of compiled libraries.
    duration : float, optional
        Shorten every run, s.
    verify : bool
        Also verify the laws and the inequalities along the runs.
    log : callable, optional
        Receives progress lines.
    parts : tuple of str, optional
        Parts of the study (:data:`auvrac.app.study.PARTS`; default all): ``paper``,
        ``saturation``, ``pe``, ``baselines``, ``campaigns``.

    Returns
    -------
    Reproduction

    Examples
    --------
    The paper's cases alone (Figs. 1-6), shortened to 2 s:

    >>> import tempfile, pathlib
    >>> from auvrac import reproduce
    >>> folder = pathlib.Path(tempfile.mkdtemp()) / "study"
    >>> rep = reproduce(folder, duration=2.0, verify=False, parts=("paper",))
    >>> sorted(int(p.stem[3:]) for p in (folder / "figures").iterdir())
    [1, 2, 3, 4, 5, 6]
    >>> sorted(rep.results)
    ['case1-rho0.3', 'case1-rho1', 'case2']
    """
    from auvrac.app.study import reproduce as _reproduce

    return _reproduce(out, cache=cache, duration=duration, log=log, verify=verify, parts=parts)
