"""The vehicle's plant as an FMI 2.0 Model Exchange FMU: variables, CasADi C, and its hooks.

Continuous states x = [eta; nu] (Fossen 2021 eq. 2.40 and 6.2: eta_dot = J(eta) nu,
M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau); input tau (body frame); outputs eta, nu
(the states) and nu_dot. The right-hand side is the generated forward dynamics of the
vehicle's model bundle (``{vehicle}_forward_dynamics``: M nu_dot solved, not inverted),
and its Jacobian with respect to [eta; nu; tau] is generated beside it by CasADi, so
``fmi2GetDirectionalDerivative`` is exact. Disturbances and currents are not in the FMU:
add a disturbance force to tau.
"""

from __future__ import annotations

import string
from pathlib import Path

import casadi as ca
import numpy as np

from auvrac.core.layout import Layout
from auvrac.core.vehicle_types import Actuators

from .variables import Group, VariableTable, vector

__all__ = ["plant_table", "plant_casadi", "plant_hooks"]

_ETA_UNITS = ("m", "m", "m", "rad", "rad", "rad")
_NU_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")


def _unit(text: str) -> str:
    """A vehicle file's unit as an FMI unit name ('' where it is none or a list)."""
    return "" if text in ("", "1", "-") or "," in text else text.replace(" ", ".")


def _force_units(actuators: Actuators) -> tuple[str, ...]:
    return tuple("N.m" if actuators.kind == "axes" and k >= 3 else "N" for k in range(len(actuators.names)))


def _actuator_groups(actuators: Actuators) -> tuple[list[Group], list[Group], list[Group]]:
    """(states, derivatives, inputs and outputs) of the actuators: lag states when the vehicle has a time
    constant, the commands and an external force as inputs, the body force as an output."""
    m, units = len(actuators.names), _force_units(actuators)
    lag = actuators.time_constant is not None
    states = [Group("thrust", tuple(f"thrust[{k + 1}]" for k in range(m)), "output", "continuous", "exact",
                    start=np.zeros(m), unit=units, description="actuator forces: " + ", ".join(actuators.names))
              ] if lag else []
    derivatives = [Group("der_thrust", tuple(f"der(thrust[{k + 1}])" for k in range(m)), "local", "continuous",
                         "calculated", unit="", description="(clip(command) - force) / T",
                         derivative_of="thrust")] if lag else []
    io = [Group("thrust_cmd", tuple(f"thrust_cmd[{k + 1}]" for k in range(m)), "input", "continuous",
                start=np.zeros(m), unit=units, description="actuator commands (clipped to the limits, deadband)"),
          vector("tau_ext", "tau_ext", 6, causality="input", variability="continuous", start=np.zeros(6),
                 unit=("N", "N", "N", "N.m", "N.m", "N.m"), description="external body force (a disturbance)"),
          vector("tau", "tau", 6, causality="output", variability="continuous", initial="calculated",
                 unit=("N", "N", "N", "N.m", "N.m", "N.m"), description="body force acting: B f + tau_ext")]
    return states, derivatives, io


def plant_table(layout: Layout, values: np.ndarray, actuators: Actuators | None = None) -> VariableTable:
    """The plant FMU's variables: states, then their derivatives, then inputs, outputs and parameters.

    Parameters
    ----------
    layout : Layout
        The model bundle's parameter vector ``p``.
    values : ndarray
        Its nominal values (the vehicle file's).
    actuators : Actuators, optional
        The vehicle's ``[actuators]``: thruster commands in, with their limits and lag.
    """
    state = {"causality": "output", "variability": "continuous", "initial": "exact"}
    names = tuple(e for b in layout.blocks for e in b.elements)
    units = tuple(_unit(b.unit) for b in layout.blocks for _ in b.elements)
    docs = tuple(b.description for b in layout.blocks for _ in b.elements)
    act_states, act_derivatives, act_io = _actuator_groups(actuators) if actuators is not None else ([], [], [])
    tau_in = [] if actuators is not None else [
        vector("tau", "tau", 6, causality="input", variability="continuous", start=np.zeros(6),
               unit=("N", "N", "N", "N.m", "N.m", "N.m"), description="body force and moment")]
    return VariableTable([
        vector("eta", "eta", 6, start=np.zeros(6), unit=_ETA_UNITS, description="NED position, zyx Euler angles",
               **state),
        vector("nu", "nu", 6, start=np.zeros(6), unit=_NU_UNITS, description="body velocities", **state),
        *act_states,
        Group("der_eta", tuple(f"der(eta[{k + 1}])" for k in range(6)), "local", "continuous", "calculated",
              unit=("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"), description="J(eta) nu",
              derivative_of="eta"),
        Group("nu_dot", tuple(f"nu_dot[{k + 1}]" for k in range(6)), "output", "continuous", "calculated",
              unit=("m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2"),
              description="M^-1 (tau - C nu - D nu - g)", derivative_of="nu"),
        *act_derivatives, *tau_in, *act_io,
        Group("p", names, "parameter", "fixed", start=np.asarray(values, float), unit=units, description=docs),
    ])


def _actuated(actuators: Actuators, B: np.ndarray, x_f: ca.SX, command: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(force, force_dot): the command through the deadband and the limits, then the lag (derive/actuators.py)."""
    lo, hi = -np.asarray(actuators.reverse, float), np.asarray(actuators.forward, float)
    dead = np.asarray(actuators.deadband, float)
    live = ca.if_else(ca.fabs(command) < dead, 0, command)
    clipped = ca.fmin(ca.fmax(live, lo), hi)
    if actuators.time_constant is None:
        return clipped, ca.SX(0, 1)
    return x_f, (clipped - x_f) / actuators.time_constant


def plant_casadi(forward_dynamics: ca.Function, n_p: int, name: str, folder: Path,
                 actuators: Actuators | None = None, B: np.ndarray | None = None) -> tuple[list[Path], int, int]:
    """CasADi C of the right-hand side (with the body force) and its Jacobian, written to ``folder``.

    ``NAME_rhs(x, u, p) -> [x_dot; tau]`` and ``NAME_jac(x, u, p) -> d[x_dot; tau]/d[x; u]`` (dense,
    column-major), x = [eta; nu (; actuator forces)], u = tau or [commands; external force].

    Parameters
    ----------
    forward_dynamics : casadi.Function
        (eta, nu, tau, p) -> (eta_dot, nu_dot).
    n_p : int
        Size of p.
    name : str
        C prefix of the two functions and of the files.
    folder : Path
    actuators : Actuators, optional
    B : ndarray (6, m), optional
        The allocation matrix, with ``actuators``.

    Returns
    -------
    (list of Path, int, int)
        ``NAME_casadi.c`` and ``NAME_casadi.h``; the reals and integers of work space they need.
    """
    eta, nu, p = ca.SX.sym("eta", 6), ca.SX.sym("nu", 6), ca.SX.sym("p", n_p)
    if actuators is None:
        x_f, u = ca.SX(0, 1), ca.SX.sym("tau", 6)
        tau, force_dot = u, ca.SX(0, 1)
    else:
        m = len(actuators.names)
        x_f = ca.SX.sym("f", m) if actuators.time_constant is not None else ca.SX(0, 1)
        command, external = ca.SX.sym("cmd", m), ca.SX.sym("tau_ext", 6)
        u = ca.vertcat(command, external)
        force, force_dot = _actuated(actuators, B, x_f, command)
        tau = ca.mtimes(ca.DM(B), force) + external                      # Fossen 2021 eq. 11.4
    eta_dot, nu_dot = forward_dynamics(eta, nu, tau, p)
    x = ca.vertcat(eta, nu, x_f)
    out = ca.vertcat(eta_dot, nu_dot, force_dot, tau)
    jac = ca.densify(ca.jacobian(out, ca.vertcat(x, u)))
    cg = ca.CodeGenerator(f"{name}_casadi", {"with_header": True, "casadi_int": "int"})
    functions = [ca.Function(f"{name}_rhs", [x, u, p], [ca.cse(out)]),
                 ca.Function(f"{name}_jac", [x, u, p], [ca.cse(jac)])]
    for f in functions:
        cg.add(f)
    cg.generate(str(folder) + "/")
    work = max(f.sz_w() for f in functions), max(f.sz_iw() for f in functions)
    return [folder / f"{name}_casadi.c", folder / f"{name}_casadi.h"], *work


_PLANT_C = string.Template(r"""
/* x = [eta; nu (; actuator forces)] at OFF_X, its derivative at OFF_DX, the inputs at OFF_U:
 * NAME_rhs gives [x_dot; tau], NAME_jac d[x_dot; tau]/d[x; u] (NX + 6 rows, NX + NU columns). */
static int plant_eval(Instance* c, int jacobian) {
    const fmi2Real* arg[3];
    fmi2Real* res[1];
    fmi2Real out[NX + 6];
    int k;
    arg[0] = c->r + OFF_X; arg[1] = c->r + OFF_U; arg[2] = c->r + OFF_P;
    res[0] = jacobian ? c->jac : out;
    if (jacobian) return ${name}_jac(arg, res, c->iw, c->w, 0) != 0;
    if (${name}_rhs(arg, res, c->iw, c->w, 0)) return 1;
    for (k = 0; k < NX + 6; k++) if (!isfinite(out[k])) return 1;
    for (k = 0; k < NX; k++) c->r[OFF_DX + k] = out[k];
#ifdef OFF_TAU_BODY
    for (k = 0; k < 6; k++) c->r[OFF_TAU_BODY + k] = out[NX + k];
#endif
    return 0;
}

static fmi2Status model_init(Instance* c) { (void)c; return fmi2OK; }

static fmi2Status model_update(Instance* c) {
    if (plant_eval(c, 0)) {
        fmu_error(c, "the plant's right-hand side is not finite here (pitch at +-90 deg, or a state that is "
                     "not finite)");
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status model_step(Instance* c, fmi2Real t, fmi2Real h) {
    (void)t; (void)h; fmu_error(c, "a Model Exchange FMU has no step"); return fmi2Error;
}

/* The row of an unknown in the Jacobian (a state as an output: -1 - its index). */
static int plant_row(fmi2ValueReference v) {
    if (v >= OFF_DX && v < OFF_DX + NX) return (int)(v - OFF_DX);
#ifdef OFF_TAU_BODY
    if (v >= OFF_TAU_BODY && v < OFF_TAU_BODY + 6) return NX + (int)(v - OFF_TAU_BODY);
#endif
    if (v >= OFF_X && v < OFF_X + NX) return -1 - (int)(v - OFF_X);
    return -100;
}

static int plant_column(fmi2ValueReference v) {
    if (v >= OFF_X && v < OFF_X + NX) return (int)(v - OFF_X);
    if (v >= OFF_U && v < OFF_U + NU) return NX + (int)(v - OFF_U);
    return -1;
}

static fmi2Status model_directional(Instance* c, const fmi2ValueReference u[], size_t nu,
                                    const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]) {
    size_t a, b;
    for (b = 0; b < nk; b++)
        if (plant_column(k[b]) < 0) { fmu_error(c, "directional derivatives are with respect to the states and "
                                                   "the inputs only"); return fmi2Error; }
    for (a = 0; a < nu; a++)
        if (plant_row(u[a]) == -100) { fmu_error(c, "directional derivatives are of the derivatives and the "
                                                    "outputs only"); return fmi2Error; }
    if (plant_eval(c, 1)) { fmu_error(c, "the plant's Jacobian could not be evaluated"); return fmi2Error; }
    for (a = 0; a < nu; a++) {
        int row = plant_row(u[a]);
        du[a] = 0.0;
        for (b = 0; b < nk; b++) {
            int col = plant_column(k[b]);
            if (row >= 0) du[a] += c->jac[row + (NX + 6) * col] * dk[b];
            else if (col == -1 - row) du[a] += dk[b];          /* an output that is a state */
        }
    }
    return fmi2OK;
}
""")


def plant_hooks(name: str, sz_w: int, sz_iw: int, table: VariableTable) -> tuple[str, str, str, str]:
    """(includes, instance fields, hooks, defines) of the plant FMU's C.

    Parameters
    ----------
    name : str
        The prefix given to :func:`plant_casadi`.
    sz_w, sz_iw : int
        Work space of its functions (reals, integers).
    table : VariableTable
        The FMU's variables (:func:`plant_table`).
    """
    keys = [g.key for g in table.groups]
    nx = sum(len(table.group(k).names) for k in ("eta", "nu", "thrust") if k in keys)
    inputs = [g for g in table.groups if g.causality == "input"]
    nu = sum(len(g.names) for g in inputs)
    defines = [f"#define NX {nx}", f"#define NU {nu}", "#define OFF_X OFF_ETA", "#define OFF_DX OFF_DER_ETA",
               f"#define OFF_U {table.offsets[inputs[0].key]}", "#define OFF_STATES OFF_X", "#define N_STATES NX",
               "#define OFF_DERIVATIVES OFF_DX"]
    if "thrust_cmd" in keys:
        defines.append("#define OFF_TAU_BODY OFF_TAU")
    includes = f'#include "{name}_casadi.h"'
    fields = (f"    fmi2Real jac[{(nx + 6) * (nx + nu)}];\n    fmi2Real w[{max(sz_w, 1)}];\n"
              f"    int iw[{max(sz_iw, 1)}];")
    return includes, fields, _PLANT_C.substitute(name=name), "\n".join(defines)
