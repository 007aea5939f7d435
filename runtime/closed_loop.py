"""A compiled closed loop with its numbers: parameters, initial state, true values.

Assembles, from a scenario, everything the generated closed-loop code takes
as input, block by block through the layouts in the code's manifest: the
plant's perturbed values, the plant's M^-1 with the unstructured inertia
perturbation, the nominal model's values, M0, K, Gamma, gains, reference,
disturbance, current, and, with actuators, their geometry, lag and the
allocation (:mod:`~auvrac.runtime.allocation`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from auvrac.core.bundle_names import closed_loop_bundle_name, closed_loop_structure
from auvrac.core.errors import ScenarioError, StaleCodeError, VehicleFileError
from auvrac.core.laws import GAINS
from auvrac.core.vehicle import Vehicle, load_vehicle

from .allocation import Allocator
from .guidance_legs import NO_LEG
from .linearize import lqr_feedback
from .loader import LoadedBundle, load_bundle, load_model
from .scenario import Scenario
from .sea_state import sea_values

__all__ = ["ClosedLoop", "allocator_for", "build_closed_loop", "guard_limits", "inertia_perturbation",
           "load_closed_loop"]


def inertia_perturbation(M: np.ndarray, size: float, seed: int) -> np.ndarray:
    """M_plant = M^1/2 (I + E) M^1/2, E symmetric with ||E||_2 = size (unstructured).

    Parameters
    ----------
    M : ndarray (6, 6)
        Symmetric positive definite inertia, kg, kg m, kg m^2.
    size : float
        Relative size in [0, 1): every generalized mass changes by at most this fraction.
    seed : int

    Returns
    -------
    ndarray (6, 6)
        Symmetric positive definite.
    """
    if size == 0:
        return M.copy()
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((6, 6))
    E = (A + A.T) / 2
    E *= size / np.linalg.norm(E, 2)
    w, V = np.linalg.eigh(M)
    root = V @ np.diag(np.sqrt(w)) @ V.T
    out = root @ (np.eye(6) + E) @ root
    return (out + out.T) / 2


def guard_limits(scenario: Scenario, vehicle: Vehicle) -> dict[str, float]:
    """The limits past which a run has left its domain (the ``guard`` block of p).

    The scenario's pitch limit (T_zyx is singular at 90 deg), an attitude
    error of 180 deg, and physical sanity bounds beyond which the numbers mean
    nothing: a force of a thousand times the vehicle's weight, a moment of
    that times ten radii of gyration (at least 1 m), 1000 m/s, 1000 rad/s.

    Parameters
    ----------
    scenario : Scenario
    vehicle : Vehicle

    Returns
    -------
    dict
        ``pitch`` and ``attitude_error`` in rad, ``force`` in N, ``moment`` in
        N m, ``speed`` in m/s, ``rate`` in rad/s.
    """
    weight = max(vehicle.weight, vehicle.mass * vehicle.gravity)
    radius = max(1.0, 10.0 * float(np.sqrt(np.max(np.linalg.eigvalsh(vehicle.inertia_tensor())) / vehicle.mass)))
    return {"pitch": scenario.simulation.pitch_limit, "attitude_error": float(np.pi), "force": 1e3 * weight,
            "moment": 1e3 * weight * radius, "speed": 1e3, "rate": 1e3}


def load_closed_loop(vehicle: Vehicle, law: str, cache: str | os.PathLike | None = None,
                     actuated: bool = False, sea: bool = False) -> LoadedBundle:
    """Load the closed-loop bundle of ``vehicle`` under ``law``.

    Parameters
    ----------
    vehicle : Vehicle
    law : str
        controller law
    cache : path, optional
    actuated : bool
        The bundle with the vehicle's actuators.
    sea : bool
        The bundle with an irregular sea's wave kinematics.
    """
    hint = (f"auvrac generate {vehicle.path} --controller {law}" + (" --actuated" if actuated else "")
            + (" --sea" if sea else ""))
    return load_bundle(closed_loop_bundle_name(vehicle.name, law, actuated, sea),
                       closed_loop_structure(vehicle, law, actuated, sea), cache, regenerate_hint=hint)


@dataclass
class ClosedLoop:
    """Numbers and compiled functions of one scenario's closed loop.

    Attributes
    ----------
    scenario : Scenario
    vehicle : Vehicle
    model, bundle : LoadedBundle
        The vehicle's model bundle and the closed-loop bundle.
    p : ndarray
        The run's parameter vector (layout ``p``).
    p_true : ndarray
        True Theta_p and the plant's M; alpha and beta at 0 until measured.
    x0 : ndarray
        Initial state (layout ``x``).
    theta_true, theta_nominal : ndarray
        The plant's and the controller model's values of Theta_p.
    adapted : list of str
    M0, K, Gamma, M_plant : ndarray
    """

    scenario: Scenario
    vehicle: Vehicle
    model: LoadedBundle
    bundle: LoadedBundle
    p: np.ndarray
    p_true: np.ndarray
    x0: np.ndarray
    theta_true: np.ndarray
    theta_nominal: np.ndarray
    adapted: list[str]
    M0: np.ndarray
    K: np.ndarray
    Gamma: np.ndarray
    M_plant: np.ndarray
    functions: dict = field(default_factory=dict, repr=False)
    """Integrators and mapped functions built for this loop, reused across runs."""
    allocator: Allocator | None = None
    """The exact allocation with limits (two-stage, offline), for a scenario with actuators
    (``[plant] actuators = true``). The runs allocate inside the generated right-hand side; this
    one serves the held mode below and checks."""
    commander: object = None
    """Optional ``commander(t, x) -> Allocation``: actuator commands from elsewhere (an exported
    controller, :mod:`~auvrac.runtime.sil`), held over each output interval (needs :attr:`held`)."""
    held: bool = False
    """Hold the actuator commands over each output interval instead of allocating in the loop: from
    :attr:`commander`, or from :attr:`allocator` at each output time (a digital allocator at the
    output rate). Set it with :meth:`hold`."""

    def hold(self, commander=None) -> None:
        """Switch to held commands (``act.held = 1``), from ``commander`` or the allocator.

        Parameters
        ----------
        commander : callable, optional
            ``commander(t, x) -> Allocation``; without it, :attr:`allocator` allocates the law's
            command at each output time.
        """
        if self.allocator is None:
            raise ValueError("held actuator commands need a scenario with actuators ([plant] actuators = true)")
        self.p = self.p.copy()
        self.p[self.bundle.layout("p").slice("act.held")] = 1.0
        self.held, self.commander = True, commander

    @property
    def law(self) -> dict:
        """The law's metadata from the manifest (uses_beta, dead zones, adapted, ...)."""
        return self.bundle.manifest["metadata"]["law"]

    def state_names(self) -> list[str]:
        """Names of the state entries."""
        return self.bundle.layout("x").element_names()

    def segment_vector(self, t_offset: float, gate: float, gate_rate: float, setpoint: np.ndarray,
                       leg: np.ndarray | None = None) -> np.ndarray:
        """The segment parameters s (layout ``s``).

        Parameters
        ----------
        t_offset : float
            run time at the segment's start, s
        gate, gate_rate : float
            disturbance onset gate and its rate, 1/s
        setpoint : ndarray (6,)
            m and rad
        leg : ndarray (6,), optional
            the guidance's ``leg`` block (runtime/guidance_legs.py); guidance off without it
        """
        return self.bundle.layout("s").pack({"t_offset": t_offset, "gate": gate, "gate_rate": gate_rate,
                                           "setpoint": setpoint, "leg": NO_LEG if leg is None else leg})

    def with_p_true(self, alpha: float, beta: float) -> np.ndarray:
        """p_true with the measured bounds alpha and beta."""
        layout = self.bundle.layout("p_true")
        out = self.p_true.copy()
        out[layout.slice("alpha")] = alpha
        out[layout.slice("beta")] = beta
        return out


def _plant_values(scenario: Scenario, vehicle: Vehicle) -> dict[str, float]:
    nominal = vehicle.nominal_values()
    plant_values = dict(nominal)
    for key, factor in scenario.uncertainty.scale.items():
        if key not in vehicle.added_mass and key not in vehicle.damping:
            raise ScenarioError(scenario.path, f"uncertainty.scale.{key}",
                                f"{vehicle.name} has no hydrodynamic derivative {key!r}",
                                "scale only coefficients of the plant: "
                                + ", ".join([*vehicle.added_mass, *vehicle.damping]))
        plant_values[key] = nominal[key] * factor
    return plant_values


def _multisine(scenario: Scenario, loop: LoadedBundle) -> dict[str, np.ndarray]:
    shape = loop.layout("p").block("ref.amplitude").shape
    amplitude, frequency, phase = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    used = [0] * 6
    for k, sine in enumerate(scenario.reference.sines):
        if used[sine.axis] >= shape[1]:
            raise ScenarioError(scenario.path, f"reference.sines[{k}]",
                                f"more than {shape[1]} sines on one axis", f"use at most {shape[1]} per axis "
                                "(the generated code's multi-sine has that many components)")
        j = used[sine.axis]
        amplitude[sine.axis, j], frequency[sine.axis, j], phase[sine.axis, j] = (
            sine.amplitude, sine.frequency, sine.phase)
        used[sine.axis] += 1
    return {"ref.amplitude": amplitude, "ref.frequency": frequency, "ref.phase": phase}


def _gamma(scenario: Scenario, vehicle: Vehicle, n_p: int) -> np.ndarray:
    diag = scenario.controller.Gamma_diag
    if len(diag) not in (1, n_p):
        raise ScenarioError(scenario.path, "controller.Gamma", f"has {len(diag)} entries, "
                            f"but {vehicle.name} adapts {n_p} parameters ({', '.join(vehicle.controller.adapted)})",
                            f"give one number or {n_p}")
    return np.diag(np.broadcast_to(np.array(diag), (n_p,)).astype(float))


def _parameter_values(scenario: Scenario, vehicle, model, loop, p_plant, p_model, M_plant, M0, Gamma,
                      nominal: dict, adapted: list) -> dict:
    """The closed loop's parameter blocks by name (the layout packs them): plant, law, environment."""
    ctl, dist, ref = scenario.controller, scenario.disturbance, scenario.reference
    values = {
        "plant": p_plant, "M_plant_inv": np.linalg.inv(M_plant), "model": p_model, "M0": M0, "K": ctl.K,
        "Gamma": Gamma, "kappa_g": 1.0 if ctl.g_eta_in_H0 else 0.0,
        **{f"gain.{g.key}": getattr(ctl, g.key) for g in GAINS},
        "ref.omega": ref.omega, "ref.zeta": ref.zeta, **_multisine(scenario, loop),
        "dist.bias": dist.bias, "dist.amplitude": dist.amplitude, "dist.phase": dist.phase,
        "dist.omega": dist.omega, "current.velocity": dist.current, "current.amplitude": dist.current_amplitude,
        "current.omega": dist.current_omega,
        "displaced_mass": vehicle.buoyancy / vehicle.gravity,
        "guidance": _guidance_constants(scenario.guidance),
        "guard": [guard_limits(scenario, vehicle)[e.removeprefix("guard.")]
                  for e in loop.layout("p").block("guard").elements],
        # The projection box (read by the laws with projection): nominal +- radius |nominal|.
        "proj.center": np.array([nominal[a] for a in adapted]),
        "proj.radius": ctl.projection_radius * np.maximum(np.abs([nominal[a] for a in adapted]), 1e-9),
    }
    if "K_lin" in loop.layout("p"):
        # the LQR baseline: its gain from the nominal model linearised at the first set-point
        values["K_lin"] = lqr_feedback(model, model.parameter_vector("p", nominal), ref.setpoints[0],
                                       np.array(ctl.lqr_Q), np.array(ctl.lqr_R))
    return values


def _guidance_constants(g) -> list[float]:
    """The ``guidance`` block of p: lookahead, kappa, speed (a finite lookahead without guidance)."""
    return [1.0, 0.0, 0.0] if g is None else [g.lookahead, g.kappa, g.speed]


def _check_inside_box(scenario: Scenario, adapted: list, theta_true, center, radius) -> None:
    """A law with projection assumes Theta_p inside its box: refuse a scenario whose plant is outside."""
    outside = np.abs(theta_true - center) > radius
    if np.any(outside):
        k = int(np.flatnonzero(outside)[0])
        raise ScenarioError(scenario.path, "controller.projection_radius",
                            f"the plant's {adapted[k]} = {theta_true[k]:.6g} lies outside the projection box "
                            f"{center[k]:.6g} +- {radius[k]:.6g}: the law's proof "
                            "assumes Theta_p inside it", "widen projection_radius (a fraction of |nominal|)")


def _theta_hat0(scenario: Scenario, vehicle, adapted: list, theta_nominal) -> np.ndarray:
    """The initial estimates: the nominal values, or the scenario's (one per adapted parameter)."""
    ctl = scenario.controller
    if ctl.theta_hat0 == "nominal":
        return theta_nominal
    theta0 = np.array(ctl.theta_hat0)
    if theta0.size != len(adapted):
        raise ScenarioError(scenario.path, "controller.theta_hat0", f"has {theta0.size} values, "
                            f"{vehicle.name} adapts {len(adapted)}", f"give {len(adapted)} values or \"nominal\"")
    return theta0


def build_closed_loop(scenario: Scenario, cache: str | os.PathLike | None = None,
                      vehicle: Vehicle | None = None) -> ClosedLoop:
    """Load the compiled code for ``scenario`` and assemble its numbers.

    Parameters
    ----------
    scenario : Scenario
    cache : path, optional
    vehicle : Vehicle, optional
        Instead of the scenario's vehicle file (software in the loop gives one with ideal actuators).

    Returns
    -------
    ClosedLoop

    Raises
    ------
    ScenarioError
        For a scale factor naming a coefficient the plant does not have, a
        Gamma or theta_hat0 of the wrong size, too many sines on an axis.
    StaleCodeError
        If the code for this vehicle and law has not been generated.
    """
    vehicle = vehicle or load_vehicle(scenario.vehicle)
    model = load_model(vehicle, cache, compiled=False)   # a few evaluations (M, M0, the LQR gain): the VM
    loop = load_closed_loop(vehicle, scenario.controller.law, cache, scenario.actuated, scenario.sea is not None)
    ctl = scenario.controller
    plant_values = _plant_values(scenario, vehicle)
    nominal = vehicle.nominal_values()
    adapted = list(vehicle.controller.adapted)
    if loop.manifest["metadata"]["law"]["adapted"] != adapted:
        raise StaleCodeError(f"{loop.name} adapts {loop.manifest['metadata']['law']['adapted']}, the vehicle "
                             f"{adapted}", f"run `auvrac generate {vehicle.path} --controller {ctl.law}`")
    p_plant = model.parameter_vector("p", plant_values)
    p_model = model.parameter_vector("p_model", nominal)
    M = np.array(model.function("M")(p_plant))
    M_plant = inertia_perturbation(M, scenario.uncertainty.inertia, scenario.uncertainty.inertia_seed)
    M0 = np.array(model.function("M_eta_model")(np.r_[0.0, 0.0, 0.0, ctl.M0_attitude], p_model))
    M0 = (M0 + M0.T) / 2
    Gamma = _gamma(scenario, vehicle, len(adapted))
    values = _parameter_values(scenario, vehicle, model, loop, p_plant, p_model, M_plant, M0, Gamma, nominal,
                               adapted)
    allocator = None
    if scenario.sea is not None:
        values.update(sea_values(scenario.sea, vehicle.gravity, loop.layout("p").block("sea.amplitude").shape[0]))
    if scenario.actuated:
        values.update(_actuator_values(vehicle))
        allocator = allocator_for(vehicle)
    p = loop.layout("p").pack(values)
    theta_true = np.array([plant_values[a] for a in adapted])
    theta_nominal = np.array([nominal[a] for a in adapted])
    if loop.manifest["metadata"]["law"].get("projection"):
        _check_inside_box(scenario, adapted, theta_true, values["proj.center"], values["proj.radius"])
    theta0 = _theta_hat0(scenario, vehicle, adapted, theta_nominal)
    initial = {
        "eta": scenario.eta0, "nu": scenario.nu0, "theta_hat": theta0, "alpha_hat": ctl.alpha_hat0,
        "beta_hat": ctl.beta_hat0, "filter": scenario.eta0, "filter_dot": np.zeros(6),
        "filter_ddot": np.zeros(6), "guidance.e_int": 0.0}
    if allocator is not None:
        initial["thrust_lag"] = np.zeros(allocator.B.shape[1])   # set from the first command (integration.py)
    x0 = loop.layout("x").pack(initial)
    p_true = loop.layout("p_true").pack({"theta_true": theta_true, "M_plant": M_plant, "alpha": 0.0, "beta": 0.0})
    closed = ClosedLoop(scenario, vehicle, model, loop, p, p_true, x0, theta_true, theta_nominal, adapted,
                        M0, ctl.K, Gamma, M_plant, allocator=allocator)
    if scenario.actuated and scenario.allocation == "held":
        closed.hold()
    return closed


def _require_actuators(vehicle: Vehicle):
    if vehicle.actuators is None:
        raise VehicleFileError(vehicle.path, "actuators", "the scenario asks for actuators "
                               "([plant] actuators = true) but the vehicle file has no [actuators] block",
                               "add one (docs/formats.md, \"[actuators]\") or remove `actuators = true`")
    return vehicle.actuators


def _actuator_values(vehicle: Vehicle) -> dict[str, object]:
    """The ``act.*`` blocks of p: thruster geometry, limits, deadband and lag (derive/actuators.py)."""
    act = _require_actuators(vehicle)
    values: dict[str, object] = {"act.lag": 0.0 if act.time_constant is None else 1.0,
                                 "act.rate": 0.0 if act.time_constant is None else 1.0 / act.time_constant,
                                 "act.forward": act.forward, "act.reverse": act.reverse,
                                 "act.deadband": act.deadband, "act.held": 0.0}
    if act.kind == "thrusters":
        values["act.position"] = vehicle.thrusters.positions
        values["act.direction"] = vehicle.thrusters.directions
    return values


def allocator_for(vehicle: Vehicle) -> Allocator:
    """The allocation of ``vehicle``'s ``[actuators]`` (B from its thrusters, or I per axis).

    Raises
    ------
    VehicleFileError
        If the vehicle has no ``[actuators]`` block.

    Parameters
    ----------
    vehicle : Vehicle
    """
    act = _require_actuators(vehicle)
    return Allocator(vehicle.actuator_matrix(), act.forward, act.reverse, act.deadband)
