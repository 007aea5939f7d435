"""A compiled closed loop with its numbers: parameters, initial state, true values.

Assembles, from a scenario, everything the generated closed-loop code takes
as input (the manifest documents the order): the plant's perturbed values,
the plant's M^-1 with the unstructured inertia perturbation, the nominal
model's values, M0, K, Gamma, gains, current, reference filter.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from auvrac.bundles import c_name, closed_loop_bundle_name, closed_loop_structure
from auvrac.vehicle import Vehicle, load_vehicle

from .loader import LoadedBundle, load_bundle, load_model
from .scenario import Scenario, ScenarioError

__all__ = ["ClosedLoop", "build_closed_loop", "inertia_perturbation", "load_closed_loop"]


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


def load_closed_loop(vehicle: Vehicle, law: str, cache: str | os.PathLike | None = None) -> LoadedBundle:
    """Load the closed-loop bundle of ``vehicle`` under ``law``.

    Parameters
    ----------
    vehicle : Vehicle
    law : str
        controller law
    cache : path, optional
    """
    return load_bundle(closed_loop_bundle_name(vehicle.name, law), closed_loop_structure(vehicle, law),
                       cache, regenerate_hint=f"auvrac generate {vehicle.path} --controller {law}")


@dataclass
class ClosedLoop:
    """Numbers and compiled functions of one scenario's closed loop.

    Attributes
    ----------
    scenario : Scenario
    vehicle : Vehicle
    model, loop : LoadedBundle
        The vehicle's model bundle and the closed-loop bundle.
    p : ndarray
        Closed-loop parameter vector (``t_offset`` at 0).
    p_out : ndarray
        True Theta_p and the plant's M, for the outputs function.
    x0 : ndarray
        Initial state.
    theta_true, theta_nominal : ndarray
        The plant's and the controller model's values of Theta_p.
    adapted : list of str
    M0, K, Gamma, M_plant : ndarray
    """

    scenario: Scenario
    vehicle: Vehicle
    model: LoadedBundle
    loop: LoadedBundle
    p: np.ndarray
    p_out: np.ndarray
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

    @property
    def t_offset_index(self) -> int:
        """Index of ``t_offset`` in :attr:`p`."""
        return self.loop.parameter_names("p").index("gain.t_offset")

    def state_names(self) -> list[str]:
        """Names of the state entries."""
        return self.loop.parameter_names("x")


def build_closed_loop(scenario: Scenario, cache: str | os.PathLike | None = None) -> ClosedLoop:
    """Load the compiled code for ``scenario`` and assemble its numbers.

    Parameters
    ----------
    scenario : Scenario
    cache : path, optional

    Returns
    -------
    ClosedLoop

    Raises
    ------
    ScenarioError
        For a scale factor naming a coefficient the plant does not have, or a
        Gamma of the wrong size.
    StaleCodeError
        If the code for this vehicle and law has not been generated.
    """
    vehicle = load_vehicle(scenario.vehicle)
    model = load_model(vehicle, cache)
    loop = load_closed_loop(vehicle, scenario.controller.law, cache)
    ctl = scenario.controller
    nominal = vehicle.nominal_values()
    plant_values = dict(nominal)
    for key, factor in scenario.uncertainty.scale.items():
        if key not in vehicle.added_mass and key not in vehicle.damping:
            raise ScenarioError(scenario.path, f"uncertainty.scale.{key}",
                                f"{vehicle.name} has no hydrodynamic derivative {key!r}",
                                "scale only coefficients of the plant: "
                                + ", ".join([*vehicle.added_mass, *vehicle.damping]))
        plant_values[key] = nominal[key] * factor
    adapted = list(vehicle.controller.adapted)
    p_plant = model.parameter_vector("p", plant_values)
    p_model = model.parameter_vector("p_model", nominal)
    prefix = c_name(vehicle.name)
    M = np.array(model[f"{prefix}_M"](p_plant))
    M_plant = inertia_perturbation(M, scenario.uncertainty.inertia, scenario.uncertainty.inertia_seed)
    eta_M0 = np.r_[0.0, 0.0, 0.0, ctl.M0_attitude]
    M0 = np.array(model[f"{prefix}_M_eta_model"](eta_M0, p_model))
    M0 = (M0 + M0.T) / 2
    n_p = len(adapted)
    if len(ctl.Gamma_diag) not in (1, n_p):
        raise ScenarioError(scenario.path, "controller.Gamma", f"has {len(ctl.Gamma_diag)} entries, "
                            f"but {vehicle.name} adapts {n_p} parameters ({', '.join(adapted)})",
                            f"give one number or {n_p}")
    Gamma = np.diag(np.broadcast_to(np.array(ctl.Gamma_diag), (n_p,)).astype(float))
    values: dict[str, float] = dict(zip(model.parameter_names("p"), p_plant, strict=True))
    values.update({f"M_plant_inv[{i}][{j}]": v for (i, j), v in np.ndenumerate(np.linalg.inv(M_plant))})
    values.update({f"model.{k}": v for k, v in zip(model.parameter_names("p_model"), p_model, strict=True)})
    for label, A in (("M0", M0), ("K", ctl.K), ("Gamma", Gamma)):
        n = A.shape[0]
        values.update({f"{label}[{i}][{j}]": float(A[i, j]) for i in range(n) for j in range(i, n)})
    gains = {"gamma_a": ctl.gamma_alpha, "gamma_b": ctl.gamma_beta, "rho": ctl.rho, "delta": ctl.delta,
             "sigma": ctl.sigma, "epsilon": ctl.epsilon, "width": ctl.dead_zone_width,
             "kappa_g": 1.0 if ctl.g_eta_in_H0 else 0.0, "t_offset": 0.0}
    values.update({f"gain.{k}": v for k, v in gains.items()})
    values.update({f"v_c[{i}]": v for i, v in enumerate(scenario.disturbance.current)})
    values.update({f"omega_ref[{i}]": v for i, v in enumerate(scenario.reference.omega)})
    values.update({f"zeta_ref[{i}]": v for i, v in enumerate(scenario.reference.zeta)})
    p = loop.parameter_vector("p", values)

    theta_true = np.array([plant_values[a] for a in adapted])
    theta_nominal = np.array([nominal[a] for a in adapted])
    if ctl.theta_hat0 == "nominal":
        theta0 = theta_nominal
    else:
        theta0 = np.array(ctl.theta_hat0)
        if theta0.size != n_p:
            raise ScenarioError(scenario.path, "controller.theta_hat0", f"has {theta0.size} values, "
                                f"{vehicle.name} adapts {n_p}", f"give {n_p} values or \"nominal\"")
    eta0 = scenario.eta0
    x0 = np.concatenate([eta0, scenario.nu0, theta0, [ctl.alpha_hat0, ctl.beta_hat0],
                         eta0, np.zeros(6), np.zeros(6)])
    p_out = np.concatenate([theta_true, M_plant.ravel()])
    return ClosedLoop(scenario, vehicle, model, loop, p, p_out, x0, theta_true, theta_nominal, adapted,
                      M0, ctl.K, Gamma, M_plant)


