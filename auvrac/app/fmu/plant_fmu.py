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

from .variables import Group, VariableTable, vector

__all__ = ["plant_table", "plant_casadi", "plant_hooks"]

_ETA_UNITS = ("m", "m", "m", "rad", "rad", "rad")
_NU_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")


def _unit(text: str) -> str:
    """A vehicle file's unit as an FMI unit name ('' where it is none or a list)."""
    return "" if text in ("", "1", "-") or "," in text else text.replace(" ", ".")


def plant_table(layout: Layout, values: np.ndarray) -> VariableTable:
    """The plant FMU's variables.

    Parameters
    ----------
    layout : Layout
        The model bundle's parameter vector ``p``.
    values : ndarray
        Its nominal values (the vehicle file's).
    """
    state = {"causality": "output", "variability": "continuous", "initial": "exact"}
    names = tuple(e for b in layout.blocks for e in b.elements)
    units = tuple(_unit(b.unit) for b in layout.blocks for _ in b.elements)
    docs = tuple(b.description for b in layout.blocks for _ in b.elements)
    return VariableTable([
        vector("eta", "eta", 6, start=np.zeros(6), unit=_ETA_UNITS, description="NED position, zyx Euler angles",
               **state),
        vector("nu", "nu", 6, start=np.zeros(6), unit=_NU_UNITS, description="body velocities", **state),
        Group("der_eta", tuple(f"der(eta[{k + 1}])" for k in range(6)), "local", "continuous", "calculated",
              unit=("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"), description="J(eta) nu",
              derivative_of="eta"),
        Group("nu_dot", tuple(f"nu_dot[{k + 1}]" for k in range(6)), "output", "continuous", "calculated",
              unit=("m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2"),
              description="M^-1 (tau - C nu - D nu - g)", derivative_of="nu"),
        vector("tau", "tau", 6, causality="input", variability="continuous", start=np.zeros(6),
               unit=("N", "N", "N", "N.m", "N.m", "N.m"), description="body force and moment"),
        Group("p", names, "parameter", "fixed", start=np.asarray(values, float), unit=units, description=docs),
    ])


def plant_casadi(forward_dynamics: ca.Function, n_p: int, name: str, folder: Path) -> tuple[list[Path], int, int]:
    """CasADi C of the right-hand side and its Jacobian, written to ``folder``.

    Parameters
    ----------
    forward_dynamics : casadi.Function
        (eta, nu, tau, p) -> (eta_dot, nu_dot).
    n_p : int
        Size of p.
    name : str
        C prefix of the two functions (``NAME_rhs``, ``NAME_jac``) and of the files.
    folder : Path

    Returns
    -------
    (list of Path, int, int)
        ``NAME_casadi.c`` and ``NAME_casadi.h``; the reals and integers of work space they need.
    """
    eta, nu, tau, p = ca.SX.sym("eta", 6), ca.SX.sym("nu", 6), ca.SX.sym("tau", 6), ca.SX.sym("p", n_p)
    eta_dot, nu_dot = forward_dynamics(eta, nu, tau, p)
    rhs = ca.vertcat(eta_dot, nu_dot)
    jac = ca.densify(ca.jacobian(rhs, ca.vertcat(eta, nu, tau)))           # 12 x 18, column-major
    cg = ca.CodeGenerator(f"{name}_casadi", {"with_header": True, "casadi_int": "int"})
    functions = [ca.Function(f"{name}_rhs", [eta, nu, tau, p], [ca.cse(rhs)]),
                 ca.Function(f"{name}_jac", [eta, nu, tau, p], [ca.cse(jac)])]
    for f in functions:
        cg.add(f)
    cg.generate(str(folder) + "/")
    work = max(f.sz_w() for f in functions), max(f.sz_iw() for f in functions)
    return [folder / f"{name}_casadi.c", folder / f"{name}_casadi.h"], *work


_PLANT_C = string.Template(r"""
static int plant_eval(Instance* c, int jacobian) {
    const fmi2Real* arg[4];
    fmi2Real* res[1];
    fmi2Real dx[12];
    int k;
    arg[0] = c->r + OFF_ETA; arg[1] = c->r + OFF_NU; arg[2] = c->r + OFF_TAU; arg[3] = c->r + OFF_P;
    res[0] = jacobian ? c->jac : dx;
    if (jacobian) { if (${name}_jac(arg, res, c->iw, c->w, 0)) return 1; return 0; }
    if (${name}_rhs(arg, res, c->iw, c->w, 0)) return 1;
    for (k = 0; k < 12; k++) if (!isfinite(dx[k])) return 1;
    for (k = 0; k < 6; k++) { c->r[OFF_DER_ETA + k] = dx[k]; c->r[OFF_NU_DOT + k] = dx[6 + k]; }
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

/* The row of an unknown in d[eta_dot; nu_dot]/d[eta; nu; tau] (states as outputs: -1 - their index). */
static int plant_row(fmi2ValueReference v) {
    if (v >= OFF_DER_ETA && v < OFF_DER_ETA + 6) return (int)(v - OFF_DER_ETA);
    if (v >= OFF_NU_DOT && v < OFF_NU_DOT + 6) return 6 + (int)(v - OFF_NU_DOT);
    if (v >= OFF_ETA && v < OFF_ETA + 12) return -1 - (int)(v - OFF_ETA);
    return -100;
}

static int plant_column(fmi2ValueReference v) {
    if (v >= OFF_ETA && v < OFF_ETA + 12) return (int)(v - OFF_ETA);
    if (v >= OFF_TAU && v < OFF_TAU + 6) return 12 + (int)(v - OFF_TAU);
    return -1;
}

static fmi2Status model_directional(Instance* c, const fmi2ValueReference u[], size_t nu,
                                    const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]) {
    size_t a, b;
    for (b = 0; b < nk; b++)
        if (plant_column(k[b]) < 0) { fmu_error(c, "directional derivatives are with respect to the states and "
                                                   "tau only"); return fmi2Error; }
    for (a = 0; a < nu; a++)
        if (plant_row(u[a]) == -100) { fmu_error(c, "directional derivatives are of the derivatives and the "
                                                    "outputs only"); return fmi2Error; }
    if (plant_eval(c, 1)) { fmu_error(c, "the plant's Jacobian could not be evaluated"); return fmi2Error; }
    for (a = 0; a < nu; a++) {
        int row = plant_row(u[a]);
        du[a] = 0.0;
        for (b = 0; b < nk; b++) {
            int col = plant_column(k[b]);
            if (row >= 0) du[a] += c->jac[row + 12 * col] * dk[b];
            else if (col == -1 - row) du[a] += dk[b];          /* an output that is a state */
        }
    }
    return fmi2OK;
}
""")


def plant_hooks(name: str, sz_w: int, sz_iw: int) -> tuple[str, str, str, str]:
    """(includes, instance fields, hooks, defines) of the plant FMU's C.

    Parameters
    ----------
    name : str
        The prefix given to :func:`plant_casadi`.
    sz_w, sz_iw : int
        Work space of its functions (reals, integers).
    """
    includes = f'#include "{name}_casadi.h"'
    defines = "#define OFF_STATES OFF_ETA\n#define N_STATES 12\n#define OFF_DERIVATIVES OFF_DER_ETA"
    fields = f"    fmi2Real jac[12 * 18];\n    fmi2Real w[{max(sz_w, 1)}];\n    int iw[{max(sz_iw, 1)}];"
    hooks = _PLANT_C.substitute(name=name)
    return includes, fields, hooks, defines
