"""The closed loop: plant + controller + adaptation + reference as one ODE, with named layouts.

Vectors (their layouts go into the manifest; the runtime fills and slices
them by name only):

- ``x``, state: eta, nu (plant), theta_hat, alpha_hat, beta_hat (controller),
  filter, filter_dot, filter_ddot (reference filter, :mod:`~auvrac.derive.reference`);
- ``p``, parameters fixed for a run: the plant's parameter vector, the plant's
  M^-1 (it carries the unstructured inertia perturbation and avoids a symbolic
  solve), the controller model's vector, M0, K, Gamma, the gains of
  :data:`auvrac.core.laws.GAINS`, the reference filter and multi-sine, the
  disturbance and the current (:mod:`~auvrac.derive.environment`), and
  the run's guard limits;
- ``s``, parameters of one segment of the run (between two known
  discontinuities): the time offset, the onset gate and the set-point; the
  integrator's parameter is [p; s];
- ``u``, the integrator's piecewise-constant input: white noise only;
- ``p_true``, for the outputs: the true Theta_p, the plant's M, and the
  bounds alpha and beta measured over the run.

Plant with a current v_c (NED), the hydrodynamic forces on the relative velocity (Fossen 2021, ch. 10):

    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g
        = tau + J^T d_eta,   nu_r = nu - nu_c.

Functions of the bundle:

- ``{bundle}_dae``: the right-hand side in CasADi's DAE signature. Past a
  guard limit (|pitch|, an attitude error, the control force or moment, a
  speed or rate) the right-hand side is 0: the state freezes where the run
  left its domain, so CVODES does not spend its steps on a trajectory past a
  singularity; the runtime ends the run at the first output past the limit;
- ``jacF``: d ode / d x only, with its sparsity, under the name CasADi's
  CVODES interface asks its oracle for (its factory takes a library function
  of that name), so that CVODES never evaluates derivatives with respect to
  the ~300 parameters;
- ``{bundle}_outputs``: forces, errors, the reference, the disturbance and
  current acting, dead-zone weights, c(t) at output times;
- ``{bundle}_diagnostics``: the true M_eta and its rate, the lumped
  uncertainty of eq. 21, the regressor and the accelerations;
- ``{bundle}_lyapunov``: V (U), the claimed bound on its rate, and the
  dissipation and supply terms of the integrated inequality (eq. 19), from
  the same expressions the verifier proves (:mod:`~auvrac.derive.claims`).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from auvrac.core.bundle_names import closed_loop_bundle_name, closed_loop_structure
from auvrac.core.laws import law_info
from auvrac.core.vehicle import Vehicle

from .actuators import actuator_model, allocation_matrix, in_loop_allocation
from .closed_loop_ports import (
    ACCELERATIONS,
    RATES,
    allocation_ports,
    diagnostic_ports,
    guidance_ports,
    lyapunov_ports,
    output_ports,
    true_inertia,
)
from .closed_loop_ports import col as _col
from .closed_loop_ports import sym as _sym
from .controllers import ControllerLaw
from .environment import current, disturbance, froude_krylov
from .functions import Bundle, FunctionSpec, Let, Port
from .guidance import GuidanceSymbols, guidance
from .law_signals import controller_law, law_lets, law_parameters
from .layout_builder import LayoutBuilder, matrix_symbols
from .model import BodyModel, body_model, earth_model
from .model_functions import ETA_UNITS, NU_UNITS, TAU_UNITS
from .reference import MULTISINE_COMPONENTS, reference
from .regressor import Regressor
from .waves import WAVE_COMPONENTS, SeaSymbols, wave_field

__all__ = ["closed_loop_bundle", "law_parameters", "law_lets", "GUARDS"]

@dataclass
class _Parts:
    """Everything the functions of the bundle are assembled from."""

    x: LayoutBuilder
    p: LayoutBuilder
    s: LayoutBuilder
    u: LayoutBuilder
    p_true: LayoutBuilder
    t_int: sp.Symbol
    lets: tuple
    ode_lets: tuple
    ode: sp.Matrix
    tau_cmd: sp.Matrix
    outputs: tuple
    diagnostics: tuple
    lyapunov: tuple
    lyapunov_lets: tuple


def _state(x: LayoutBuilder, plant_b: BodyModel, law: ControllerLaw, reg: Regressor):
    sig = law.sig
    eta = x.add("eta", plant_b.eta, ETA_UNITS, "position and Euler angles (zyx), NED",
                elements=["x", "y", "z", "phi", "theta", "psi"])
    nu = x.add("nu", plant_b.nu, NU_UNITS, "body-fixed velocities",
               elements=["u", "v", "w", "p", "q", "r"])
    x.add("theta_hat", sig.Theta_hat, "SI of each parameter", "estimates of Theta_p (eq. 9)",
          elements=[f"theta_hat[{q.name}]" for q in reg.adapted])
    x.add("alpha_hat", sp.Matrix([sig.alpha_hat]), "N m", "estimate of alpha (eq. 10)")
    x.add("beta_hat", sp.Matrix([sig.beta_hat]), "N", "estimate of beta (eq. 23); constant without it")
    x_f = x.add("filter", _col("x_f", 6), ETA_UNITS, "reference filter state (Fossen 2021 eq. 12.12)")
    x_f_dot = x.add("filter_dot", _col("x_f_dot", 6), RATES, "its first derivative")
    x_f_ddot = x.add("filter_ddot", _col("x_f_ddot", 6), ACCELERATIONS, "its second derivative")
    x.add("guidance.e_int", sp.Matrix([_sym("guidance.e_int")]), "m",
          "ILOS integral of the cross-track error (derive/guidance.py); restarts at each leg")
    return eta, nu, x_f, x_f_dot, x_f_ddot


def _parameters(p: LayoutBuilder, plant_b: BodyModel, model_b: BodyModel, law: ControllerLaw):
    p.add("plant", sp.Matrix([q.symbol for q in plant_b.parameters]), "see elements",
          "the plant's parameter vector (its model bundle's p, same order)",
          elements=[q.name for q in plant_b.parameters])
    M_inv = p.add("M_plant_inv", matrix_symbols("M_plant_inv", 6, 6), "1/kg, 1/(kg m), 1/(kg m^2)",
                  "inverse of the plant's (perturbed) inertia M, row by row", packing="matrix")
    own, binding, kappa_g = law_parameters(p, model_b, law)
    return M_inv, own, binding, kappa_g


#: The guard limits, in the order of the ``guard`` block of p.
GUARDS = (("pitch", "rad", "|theta| beyond it: T_zyx is singular at 90 deg"),
          ("attitude_error", "rad", "an attitude error beyond it"),
          ("force", "N", "||tau[0:3]|| beyond it"),
          ("moment", "N m", "||tau[3:6]|| beyond it"),
          ("speed", "m/s", "||nu[0:3]|| beyond it"),
          ("rate", "rad/s", "||nu[3:6]|| beyond it"))


def _running(guard: sp.Matrix, eta: sp.Matrix, nu: sp.Matrix, e: sp.Matrix, tau: sp.Matrix) -> sp.Expr:
    """1 inside the guard limits, 0 past any of them (squared norms: no square roots)."""
    pitch, attitude, force, moment, speed, rate = guard
    sq = lambda v: sum(c**2 for c in v)  # noqa: E731
    past = sp.Or(sp.Abs(eta[4]) > pitch, *(sp.Abs(e[k]) > attitude for k in (3, 4, 5)),
                 sq(tau[:3]) > force**2, sq(tau[3:]) > moment**2, sq(nu[:3]) > speed**2, sq(nu[3:]) > rate**2)
    return sp.Piecewise((0, past), (1, True))


def _environment_parameters(p: LayoutBuilder):
    ref = {
        "omega": p.add("ref.omega", _col("ref.omega", 6), "rad/s", "reference filter bandwidth per axis"),
        "zeta": p.add("ref.zeta", _col("ref.zeta", 6), "-", "reference filter damping ratio per axis"),
        "amplitude": p.add("ref.amplitude", matrix_symbols("ref.amplitude", 6, MULTISINE_COMPONENTS),
                           ETA_UNITS, "multi-sine amplitudes, axis by component", packing="matrix"),
        "frequency": p.add("ref.frequency", matrix_symbols("ref.frequency", 6, MULTISINE_COMPONENTS),
                           "rad/s", "multi-sine frequencies", packing="matrix"),
        "phase": p.add("ref.phase", matrix_symbols("ref.phase", 6, MULTISINE_COMPONENTS), "rad",
                       "multi-sine phases", packing="matrix"),
    }
    dist = {
        "bias": p.add("dist.bias", _col("dist.bias", 6), TAU_UNITS, "bias of the periodic disturbance, earth frame"),
        "amplitude": p.add("dist.amplitude", _col("dist.amplitude", 6), TAU_UNITS, "its amplitude"),
        "phase": p.add("dist.phase", _col("dist.phase", 6), "rad", "its phase per axis"),
        "omega": p.add("dist.omega", sp.Matrix([_sym("dist.omega")]), "rad/s", "its frequency")[0],
    }
    cur = {
        "v0": p.add("current.velocity", _col("current.velocity", 3), "m/s", "mean current, NED"),
        "amplitude": p.add("current.amplitude", _col("current.amplitude", 3), "m/s",
                           "amplitude of its slow variation, NED"),
        "omega": p.add("current.omega", sp.Matrix([_sym("current.omega")]), "rad/s",
                       "frequency of its slow variation")[0],
    }
    return ref, dist, cur


def _segment(s: LayoutBuilder):
    t_offset = s.add("t_offset", sp.Matrix([_sym("t_offset")]), "s", "run time at the segment's start")[0]
    gate0 = s.add("gate", sp.Matrix([_sym("gate")]), "-", "disturbance onset gate at the segment's start")[0]
    gate_rate = s.add("gate_rate", sp.Matrix([_sym("gate_rate")]), "1/s", "its rate within the segment")[0]
    setpoint = s.add("setpoint", _col("setpoint", 6), ETA_UNITS, "set-point in force on the segment")
    return t_offset, gate0, gate_rate, setpoint


def _guidance_symbols(p: LayoutBuilder, s: LayoutBuilder) -> GuidanceSymbols:
    """The ``guidance`` block of p (run constants) and the ``leg`` block of s (derive/guidance.py)."""
    consts = p.add("guidance", sp.Matrix([_sym(f"guidance.{n}") for n in ("lookahead", "kappa", "speed")]),
                   "m, -, m/s", "LOS lookahead Delta, ILOS gain kappa (0: LOS), along-path speed U",
                   elements=["guidance.lookahead", "guidance.kappa", "guidance.speed"])
    names = ("on", "x", "y", "course", "along0", "depth")
    leg = s.add("leg", sp.Matrix([_sym(f"leg.{n}") for n in names]), "-, m, m, rad, m, m",
                "guidance on (1) or off (0), the leg's first waypoint, its course, the along-path "
                "point's distance along it at the segment's start, its depth",
                elements=[f"leg.{n}" for n in names])
    return GuidanceSymbols(*consts, *leg, _sym("guidance.e_int"))


def _sea_symbols(p: LayoutBuilder) -> SeaSymbols:
    """The ``sea.*`` blocks of p: the irregular sea's components (derive/waves.py)."""
    K = WAVE_COMPONENTS
    blocks = [("amplitude", "m", "component amplitudes a_i"), ("omega", "rad/s", "their frequencies"),
              ("k", "rad/m", "their wave numbers |k_i|"), ("kx", "rad/m", "wave-number vectors, north"),
              ("ky", "rad/m", "wave-number vectors, east"), ("phase", "rad", "their phases")]
    cols = [p.add(f"sea.{n}", _col(f"sea.{n}", K), unit, text) for n, unit, text in blocks]
    depth = p.add("sea.depth", sp.Matrix([_sym("sea.depth", positive=True)]), "m", "water depth")[0]
    return SeaSymbols(*cols, depth)


def _actuators(vehicle: Vehicle, p: LayoutBuilder, u: LayoutBuilder, x: LayoutBuilder, tau: sp.Matrix):
    """Parameter, input and state blocks of the actuators; their model and allocation (derive/actuators.py).

    Returns the actuator model, the allocation of ``tau`` and the saturation indicator the laws read.
    """
    act = vehicle.actuators
    m = act.count
    if act.kind == "thrusters":
        positions = p.add("act.position", matrix_symbols("act.position", m, 3), "m",
                          "thruster positions r_i in body axes, row by row", packing="matrix")
        directions = p.add("act.direction", matrix_symbols("act.direction", m, 3), "-",
                           "unit thrust directions e_i, row by row", packing="matrix")
        B = allocation_matrix(positions, directions)
    else:
        B = sp.eye(6)
    unit = "N (N m for moment axes)"
    forward = p.add("act.forward", _col("act.forward", m, positive=True), unit, "largest forward force",
                    elements=list(act.names))
    reverse = p.add("act.reverse", _col("act.reverse", m, positive=True), unit,
                    "largest reverse force (magnitude)", elements=list(act.names))
    deadband = p.add("act.deadband", _col("act.deadband", m, nonnegative=True), unit,
                     "commands of smaller magnitude are zeroed", elements=list(act.names))
    lag = p.add("act.lag", sp.Matrix([_sym("act.lag")]), "-", "1: first-order lag; 0: force = command")[0]
    rate = p.add("act.rate", sp.Matrix([_sym("act.rate")]), "1/s", "1 / time constant")[0]
    held = p.add("act.held", sp.Matrix([_sym("act.held")]), "-",
                 "1: the commands are the input u, held over each output interval; 0: allocated in the loop")[0]
    u_command = u.add("command", _col("act.command", m), unit,
                      "actuator commands held over the output interval (act.held = 1)", elements=list(act.names))
    u_sat = u.add("saturation", sp.Matrix([_sym("act.saturation")]), "-",
                  "1 while the held commands do not meet the commanded force (act.held = 1)")[0]
    allocation = in_loop_allocation(B, tau, forward, reverse, deadband, per_axis=act.kind != "thrusters")
    command = held * u_command + (1 - held) * allocation.command
    sat = held * u_sat + (1 - held) * allocation.saturation
    state = x.add("thrust_lag", _col("act.force", m), unit, "actuator forces (lag states)",
                  elements=[f"thrust_lag[{n}]" for n in act.names])
    return actuator_model(B, command, state, lag, rate), allocation, command, sat


_NU_R = _col("nu_r", 6)


def _plant_lets(plant_b: BodyModel, nu: sp.Matrix, cur, d_sym: sp.Matrix, d) -> tuple:
    """The relative velocity nu_r = nu - nu_c (the current) and the disturbance, as lets."""
    return (Let(_NU_R, value=nu - cur.nu_c), Let(d_sym, value=d.d_eta))


def _hydro(plant_b: BodyModel, nu: sp.Matrix) -> sp.Matrix:
    """C_A(nu_r) nu_r + D(nu_r) nu_r: hydrodynamic forces act on the velocity relative to the current."""
    to_rel = dict(zip(nu, _NU_R, strict=True))
    return plant_b.C_A.xreplace(to_rel) * _NU_R + plant_b.D.xreplace(to_rel) * _NU_R


def _guard_block(p: LayoutBuilder) -> sp.Matrix:
    """The ``guard`` block of p: the limits past which the state freezes (:data:`GUARDS`)."""
    return p.add("guard", sp.Matrix([_sym(f"guard.{g}") for g, _, _ in GUARDS]),
                 ", ".join(unit for _, unit, _ in GUARDS), "limits past which the state freezes",
                 elements=[f"guard.{g}" for g, _, _ in GUARDS])


def _parts(vehicle: Vehicle, law_name: str, actuated: bool = False,
           sea: bool = False) -> tuple[_Parts, ControllerLaw, Regressor]:
    plant_b = body_model(vehicle, "plant")
    plant = earth_model(plant_b)
    model_b, model, reg, sig0, law = controller_law(vehicle, law_name)
    sig = law.sig
    x, p, s, u, p_true = (LayoutBuilder(v) for v in ("x", "p", "s", "u", "p_true"))
    eta, nu, x_f, x_f_dot, x_f_ddot = _state(x, plant_b, law, reg)
    M_inv, own, binding, kappa_g = _parameters(p, plant_b, model_b, law)
    ref_p, dist_p, cur_p = _environment_parameters(p)
    guard = _guard_block(p)
    displaced, sea_sym = _fluid_blocks(p, sea)
    t_offset, gate0, gate_rate, setpoint = _segment(s)
    guide_sym = _guidance_symbols(p, s)
    noise = u.add("noise", _col("noise", 6), TAU_UNITS, "white-noise sample of the output interval, earth frame")
    tau_eta_sym, tau_sym, nu_dot_sym = _col("tau_eta", 6), _col("tau", 6), _col("nu_dot", 6)
    actuators, allocation, command, sat = (_actuators(vehicle, p, u, x, tau_sym) if actuated
                                           else (None, None, None, sp.S.Zero))
    theta_true, M_plant, alpha, beta = _truth(p_true, sig.p)

    t_int, J = _sym("t_int"), plant_b.J
    eta_dot_sym, d_sym = _col("eta_dot", 6), _col("d_eta", 6)
    guide = guidance(guide_sym, eta, t_int, setpoint)
    ref = reference(sig.t, x_f, x_f_dot, x_f_ddot, guide.setpoint, ref_p["omega"], ref_p["zeta"],
                    ref_p["amplitude"], ref_p["frequency"], ref_p["phase"])
    d = disturbance(sig.t, gate0 + gate_rate * t_int, dist_p["bias"], dist_p["amplitude"], dist_p["omega"],
                    dist_p["phase"], noise)
    cur = _fluid(sig.t, eta, nu, J, eta_dot_sym, cur_p, sea_sym)

    # The law's symbols bound to the loop's: gains to parameter blocks, signals to lets.
    # (The declared law is an expression in sig0's symbols, whatever it makes of its gains.)
    binding[sig0.sat] = sat          # the allocation's saturation indicator (0 with ideal actuators)
    bind = lambda e: e.xreplace(binding)  # noqa: E731

    law_signals, H0_total = law_lets(law, reg, model.g_eta, own, kappa_g, eta, eta_dot_sym, ref.eta_des,
                                     ref.eta_des_dot, ref.eta_des_ddot, tau_eta_sym, bind)
    lets = (
        Let(sp.Matrix([sig.t]), value=sp.Matrix([t_int + t_offset])),
        Let(eta_dot_sym, value=J * nu),
        *_plant_lets(plant_b, nu, cur, d_sym, d),
        *law_signals,
        Let(tau_sym, value=J.T * tau_eta_sym),                           # tau = J^T tau_eta
    ) + (() if allocation is None else allocation.lets)
    # The force on the plant: the command itself, or what the actuators make of it.
    tau_plant = tau_sym if actuators is None else actuators.tau
    tau_fluid_sym = _col("tau_fluid", 6)
    lets += (Let(tau_fluid_sym, value=_fluid_force(plant_b, cur, J, displaced, nu)),
             Let(nu_dot_sym, value=M_inv * (tau_plant + J.T * d_sym - plant_b.C_RB * nu + tau_fluid_sym
                                            - plant_b.g)),)
    running = _sym("running")
    ode_lets = lets + (Let(sp.Matrix([running]), value=sp.Matrix([_running(guard, eta, nu, sig.e, tau_sym)])),)
    rates = (eta_dot_sym, nu_dot_sym, x_f_dot, x_f_ddot, ref.x_f_dddot, sp.Matrix([guide.e_int_dot]))
    ode = running * _ode(law, bind, rates, actuators)
    M_eta_true, M_eta_dot_true, eta_dd = true_inertia(plant_b, plant, M_plant, eta_dot_sym, nu_dot_sym)
    # the lumped uncertainty of eq. 20-21, (M0 + M_Delta) eta_dd + H0 + zeta Theta_p = tau_eta - Delta
    Delta = tau_eta_sym - M_eta_true * eta_dd - H0_total - sig.zeta * theta_true
    outputs = (output_ports(law, ref, cur, bind, tau_plant, tau_sym, tau_eta_sym, d_sym, actuators)
               + guidance_ports(guide, cur, tau_fluid_sym)
               + (() if actuators is None else allocation_ports(allocation, command, sat)))
    diagnostics = diagnostic_ports(sig, eta_dd, nu_dot_sym, M_eta_true, M_eta_dot_true, Delta)
    lyapunov, lyapunov_lets = lyapunov_ports(law, lets, bind, theta_true, eta_dd, M_eta_true, M_eta_dot_true,
                                              Delta, alpha, beta)
    parts = _Parts(x, p, s, u, p_true, t_int, lets, ode_lets, ode, tau_sym, outputs, diagnostics, lyapunov,
                   lyapunov_lets)
    return parts, law, reg


def _ode(law: ControllerLaw, bind, rates: tuple, actuators) -> sp.Matrix:
    """The right-hand side in the order of the state x: the plant, the estimates, the filter, the guidance,
    the actuators' lags (``rates``: eta_dot, nu_dot, the filter's three rates, e_int_dot)."""
    eta_dot, nu_dot, x_f_dot, x_f_ddot, x_f_dddot, e_int_dot = rates
    return sp.Matrix.vstack(
        eta_dot, nu_dot, law.Theta_hat_dot.applyfunc(bind),
        sp.Matrix([bind(law.alpha_hat_dot), bind(law.beta_hat_dot) if law.uses_beta else 0]),
        x_f_dot, x_f_ddot, x_f_dddot, e_int_dot, *(() if actuators is None else (actuators.force_dot,)))


def _fluid_blocks(p: LayoutBuilder, sea: bool) -> tuple[sp.Symbol, SeaSymbols | None]:
    """The displaced mass (for the Froude-Krylov force) and, in a sea, the waves' blocks of p."""
    displaced = p.add("displaced_mass", sp.Matrix([_sym("displaced_mass")]), "kg",
                      "rho V = buoyancy / g, for the Froude-Krylov force")[0]
    return displaced, (_sea_symbols(p) if sea else None)


def _fluid(t: sp.Symbol, eta: sp.Matrix, nu: sp.Matrix, J: sp.Matrix, eta_dot: sp.Matrix, cur_p: dict,
           sea_sym: SeaSymbols | None):
    """The fluid at the vehicle: the current, plus the waves' field at its position in a sea."""
    waves = None if sea_sym is None else wave_field(t, eta[:3, :], sea_sym)
    return current(t, J[:3, :3], nu[3:, :], cur_p["v0"], cur_p["amplitude"], cur_p["omega"], waves,
                   eta_dot[:3, :])


def _fluid_force(plant_b: BodyModel, cur, J: sp.Matrix, displaced: sp.Symbol, nu: sp.Matrix) -> sp.Matrix:
    """The fluid's force on the body: added mass of the flow's acceleration, Froude-Krylov, C_A and D on nu_r."""
    return (plant_b.M_A * cur.nu_c_dot + froude_krylov(J[:3, :3], cur.a_c, displaced, _r_b(plant_b))
            - _hydro(plant_b, nu))


def _r_b(plant_b: BodyModel) -> sp.Matrix:
    """The plant's centre of buoyancy, body axes (its parameter symbols)."""
    by_name = {q.name: q.symbol for q in plant_b.parameters}
    return sp.Matrix([by_name["x_b"], by_name["y_b"], by_name["z_b"]])


def _truth(p_true: LayoutBuilder, n_adapted: int):
    """The plant's true values, for the outputs that check the proof along a run: Theta_p, M, alpha, beta."""
    theta_true = p_true.add("theta_true", _col("theta_true", n_adapted), "SI", "the plant's Theta_p")
    M_plant = p_true.add("M_plant", matrix_symbols("M_plant", 6, 6), "kg...", "the plant's (perturbed) M",
                         packing="matrix")
    alpha = p_true.add("alpha", sp.Matrix([_sym("alpha")]), "kg...", "max(alpha1, alpha2) over the run")[0]
    beta = p_true.add("beta", sp.Matrix([_sym("beta")]), "N", "max ||Delta|| over the run")[0]
    return theta_true, M_plant, alpha, beta


def closed_loop_bundle(vehicle: Vehicle, law_name: str, actuated: bool = False, sea: bool = False) -> Bundle:
    """Generate-ready closed loop of ``vehicle`` under the registered law ``law_name``.

    Parameters
    ----------
    vehicle : Vehicle
    law_name : str
        A law of :mod:`auvrac.core.laws` (``theorem1``, ``theorem2``, ``remark5``, ...).
    actuated : bool
        With the vehicle's actuators between the law and the plant (derive/actuators.py):
        extra ``thrust`` states, ``command`` and ``saturation`` inputs, a ``command``
        function giving the commanded force to the allocation.
    sea : bool
        With an irregular sea's Airy kinematics (derive/waves.py): ``sea.*``
        parameter blocks of :data:`~auvrac.derive.waves.WAVE_COMPONENTS` components.

    Returns
    -------
    Bundle
        The functions of the module docstring, with the layouts of x, p, s, u
        and p_true and the law's metadata.
    """
    info = law_info(law_name)
    parts, law, reg = _parts(vehicle, law_name, actuated, sea)
    name = closed_loop_bundle_name(vehicle.name, law_name, actuated, sea)
    empty = sp.zeros(0, 1)
    t_port = Port("t", sp.Matrix([parts.t_int]), "s", "integrator time (t + t_offset is the run's time)")
    x_port = Port("x", parts.x.column(), "see layouts.x", "closed-loop state")
    ps_port = Port("p", sp.Matrix.vstack(parts.p.column(), parts.s.column()), "see layouts.p, layouts.s",
                   "run parameters p, then segment parameters s")
    p_port = Port("p", parts.p.column(), "see layouts.p", "run parameters")
    s_port = Port("s", parts.s.column(), "see layouts.s", "segment parameters")
    u_port = Port("u", parts.u.column(), "see layouts.u", "white noise, piecewise constant")
    true_port = Port("p_true", parts.p_true.column(), "see layouts.p_true", "true values for the outputs")
    dae = FunctionSpec(f"{name}_dae", (t_port, x_port, Port("z", empty, "", "none"), ps_port, u_port),
                       (Port("ode", parts.ode, "d/dt of x", "closed-loop right-hand side"),
                        Port("alg", empty, "", ""), Port("quad", empty, "", ""), Port("zero", empty, "", "")),
                       f"{law.description}: closed loop for CVODES", lets=parts.ode_lets, dae=True,
                       integrator_jacobian=True)
    signature = (t_port, x_port, p_port, s_port, u_port, true_port)
    outputs = FunctionSpec(f"{name}_outputs", signature, parts.outputs,
                           "closed-loop signals at an output time", lets=parts.lets, at_outputs=True)
    diagnostics = FunctionSpec(f"{name}_diagnostics", signature, parts.diagnostics,
                               "true inertia and its rate, lumped uncertainty, regressor, accelerations",
                               lets=parts.lets, at_outputs=True)
    lyapunov = FunctionSpec(f"{name}_lyapunov", signature, parts.lyapunov,
                            "Lyapunov function and the claimed bound on its rate", lets=parts.lyapunov_lets,
                            at_outputs=True)
    functions = (dae, outputs, diagnostics, lyapunov)
    if actuated:
        functions += (FunctionSpec(f"{name}_command", (t_port, x_port, p_port, s_port, u_port),
                                   (Port("tau_cmd", parts.tau_cmd, TAU_UNITS, "commanded body force, J^T tau_eta"),),
                                   "the force the law commands, for the allocation", lets=parts.lets),)
    metadata = {
        "name": law_name, "description": info.description, "uses_beta": law.uses_beta,
        "dead_zone_alpha": law.dead_zone_alpha is not None, "dead_zone_beta": law.dead_zone_beta is not None,
        "gains": list(info.gains), "adapted": [q.name for q in reg.adapted],
        "dae_parameter": ["p", "s"], "saturation_aware": law.saturation_aware,
        "projection": law.projection is not None, "c_floor": law.c_floor is not None,
    }
    return Bundle(name=name, functions=functions,
                  layouts={k: getattr(parts, k).layout() for k in ("x", "p", "s", "u", "p_true")},
                  structure=closed_loop_structure(vehicle, law_name, actuated, sea),
                  metadata={"prefix": name, "law": metadata})
