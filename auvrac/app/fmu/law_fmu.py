"""The exported law as an FMI 2.0 Co-Simulation FMU: variables and the C of its step.

The FMU wraps the C99 package of :mod:`auvrac.app.export` unchanged (its sources are in
the FMU's ``sources/``). One ``fmi2DoStep(t, h)`` is one ``PREFIX_step`` of the package:
the command from the inputs set for time t, then the estimates advanced by h. The
outputs after the step are that command: a master that holds them over [t, t + h] runs
the loop exactly as the package's software-in-the-loop run does (no computational delay);
one that applies them from t + h adds one sample of delay, as a real computer might.
"""

from __future__ import annotations

import string

import numpy as np

from auvrac.core.layout import Layout

from .variables import Group, VariableTable, vector

__all__ = ["law_table", "law_hooks"]

_ETA_UNITS = ("m", "m", "m", "rad", "rad", "rad")
_NU_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
_ACC_UNITS = ("m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2")
_TAU_UNITS = ("N", "N", "N", "N.m", "N.m", "N.m")


def _gain_names(layout: Layout) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """FMI names ``gains.<element>`` of the law's parameter vector, and a description of each."""
    names, docs = [], []
    for b in layout.blocks:
        for element in b.elements:
            names.append(f"gains.{b.name}.{element}" if b.name == "model" else f"gains.{element}")
            docs.append(f"{b.description} ({b.unit})")
    return tuple(names), tuple(docs)


def _inputs() -> list[Group]:
    real = {"causality": "input", "variability": "continuous"}
    return [vector("eta", "eta", 6, start=np.zeros(6), unit=_ETA_UNITS,
                   description="measured NED position and zyx Euler angles", **real),
            vector("nu", "nu", 6, start=np.zeros(6), unit=_NU_UNITS, description="measured body velocities", **real),
            vector("eta_des", "eta_des", 6, start=np.zeros(6), unit=_ETA_UNITS, description="reference", **real),
            vector("eta_des_dot", "eta_des_dot", 6, start=np.zeros(6), unit=_NU_UNITS,
                   description="its rate (earth frame)", **real),
            vector("eta_des_ddot", "eta_des_ddot", 6, start=np.zeros(6), unit=_ACC_UNITS,
                   description="its acceleration", **real),
            vector("saturated_in", "saturated_in", 1, start=np.zeros(1),
                   description="1 while the actuators could not produce the last command (anti-windup laws "
                               "read it; feed back the output saturated)", **real)]


def _outputs(n_act: int, actuators: list[str]) -> list[Group]:
    out = {"causality": "output", "variability": "discrete", "initial": "calculated"}
    return [vector("tau", "tau", 6, unit=_TAU_UNITS, description="body force and moment to command, limited",
                   **out),
            vector("tau_eta", "tau_eta", 6, unit=_TAU_UNITS, description="the law's earth-frame force "
                   "(paper eq. 6), before the limits", **out),
            Group("thrust", tuple(f"thrust[{k + 1}]" for k in range(n_act)),
                  unit="", description="actuator forces (N or N m): " + ", ".join(actuators), **out),
            vector("saturated", "saturated", 1, kind="Integer", description="1 if a limit acted", **out)]


def law_table(layout: Layout, numbers: dict, n_theta: int, actuators: list[str]) -> VariableTable:
    """The law FMU's variables.

    Parameters
    ----------
    layout : Layout
        The law's parameter vector ``p``.
    numbers : dict
        Start values as the package's ``PREFIX_params_default`` gives them: ``p``, ``tau_max``,
        ``tau_rate_max``, ``theta_hat0``, ``alpha_hat0``, ``beta_hat0``, ``update``,
        ``allocation``, ``forward``, ``reverse``.
    n_theta : int
        Adapted parameters.
    actuators : list of str
        Actuator names.
    """
    n_act = len(actuators)
    names, docs = _gain_names(layout)
    tunable = {"causality": "parameter", "variability": "tunable"}
    fixed = {"causality": "parameter", "variability": "fixed"}
    local = {"causality": "local", "variability": "discrete", "initial": "calculated"}
    groups = [*_inputs(), *_outputs(n_act, actuators),
              Group("p", names, start=np.asarray(numbers["p"]), description=docs, **tunable),
              vector("tau_max", "tau_max", 6, start=numbers["tau_max"], unit=_TAU_UNITS,
                     description="|tau_i| <= tau_max (INF: no limit)", **tunable),
              vector("tau_rate_max", "tau_rate_max", 6, start=numbers["tau_rate_max"],
                     unit=("N/s", "N/s", "N/s", "N.m/s", "N.m/s", "N.m/s"),
                     description="slew-rate limit per second (INF: none)", **tunable),
              vector("theta_hat0", "theta_hat0", n_theta, start=numbers["theta_hat0"],
                     description="initial Theta_hat (SI of each parameter)", **fixed),
              vector("alpha_hat0", "alpha_hat0", 1, start=[numbers["alpha_hat0"]], unit="N.m",
                     description="initial alpha_hat", **fixed),
              vector("beta_hat0", "beta_hat0", 1, start=[numbers["beta_hat0"]], unit="N",
                     description="initial beta_hat", **fixed),
              vector("update", "update", 1, kind="Integer", start=[numbers["update"]],
                     description="estimates integrated by 0 forward Euler, 1 Adams-Bashforth 2", **fixed),
              vector("allocation", "allocation", n_act * 6, start=numbers["allocation"],
                     description="P row by row: thrust = clip(P tau)", **fixed),
              vector("forward", "forward", n_act, start=numbers["forward"],
                     description="largest forward force of each actuator (N or N m)", **fixed),
              vector("reverse", "reverse", n_act, start=numbers["reverse"],
                     description="largest reverse force of each actuator (N or N m)", **fixed),
              vector("theta_hat", "theta_hat", n_theta, description="estimates of Theta_p", **local),
              vector("alpha_hat", "alpha_hat", 1, unit="N.m", description="estimate of alpha", **local),
              vector("beta_hat", "beta_hat", 1, unit="N", description="estimate of beta", **local),
              vector("t_law", "t_law", 1, unit="s", description="time since the law started", **local)]
    return VariableTable(groups)


_LAW_C = string.Template(r"""
static void copy_in(${p}_real* to, const fmi2Real* from, int n) { int k; for (k = 0; k < n; k++) to[k] = from[k]; }
static void copy_out(fmi2Real* to, const ${p}_real* from, int n) { int k; for (k = 0; k < n; k++) to[k] = from[k]; }

/* The package's params from the FMU's parameters (tunable ones take effect at the next step). */
static void law_params(Instance* c) {
    ${p}_real v[N_P];
    copy_in(v, c->r + OFF_P, N_P);
    ${p}_gains_from_vector(v, &c->params.gains);
    copy_in(c->params.limits.tau_max, c->r + OFF_TAU_MAX, 6);
    copy_in(c->params.limits.tau_rate_max, c->r + OFF_TAU_RATE_MAX, 6);
    copy_in(c->params.theta_hat0, c->r + OFF_THETA_HAT0, N_THETA_HAT0);
    c->params.alpha_hat0 = c->r[OFF_ALPHA_HAT0];
    c->params.beta_hat0 = c->r[OFF_BETA_HAT0];
    c->params.update = c->i[OFF_UPDATE];
    copy_in(c->params.allocation, c->r + OFF_ALLOCATION, N_ALLOCATION);
    copy_in(c->params.forward, c->r + OFF_FORWARD, N_FORWARD);
    copy_in(c->params.reverse, c->r + OFF_REVERSE, N_REVERSE);
}

static void law_publish(Instance* c) {
    copy_out(c->r + OFF_THETA_HAT, c->state.theta_hat, N_THETA_HAT);
    c->r[OFF_ALPHA_HAT] = c->state.alpha_hat;
    c->r[OFF_BETA_HAT] = c->state.beta_hat;
    c->r[OFF_T_LAW] = c->state.t;
}

static const char* law_status(int s) {
    if (s == ${P}_BAD_INPUT) return "a non-finite measurement, reference, parameter or state: nothing changed";
    if (s == ${P}_BAD_DT) return "the step size is <= 0 or not finite: nothing changed";
    if (s == ${P}_BAD_RESULT) return "the law produced a non-finite value: nothing changed";
    return "the law refused the step";
}

static fmi2Status model_init(Instance* c) {
    int s;
    law_params(c);
    s = ${p}_init(&c->state, &c->params);
    if (s != ${P}_OK) { fmu_error(c, law_status(s)); return fmi2Error; }
    law_publish(c);
    return fmi2OK;
}

static fmi2Status model_update(Instance* c) { (void)c; return fmi2OK; }

static fmi2Status model_step(Instance* c, fmi2Real t, fmi2Real h) {
    ${p}_measurement m;
    ${p}_reference ref;
    ${p}_output out;
    int s;
    copy_in(m.eta, c->r + OFF_ETA, 6);
    copy_in(m.nu, c->r + OFF_NU, 6);
    m.saturated = c->r[OFF_SATURATED_IN];
    copy_in(ref.eta_des, c->r + OFF_ETA_DES, 6);
    copy_in(ref.eta_des_dot, c->r + OFF_ETA_DES_DOT, 6);
    copy_in(ref.eta_des_ddot, c->r + OFF_ETA_DES_DDOT, 6);
    law_params(c);
    s = ${p}_step(&m, &ref, &c->state, &c->params, (${p}_real)h, &out);
    if (s != ${P}_OK) { fmu_error(c, law_status(s)); return fmi2Error; }
    copy_out(c->r + OFF_TAU, out.tau, 6);
    copy_out(c->r + OFF_TAU_ETA, out.tau_eta, 6);
    copy_out(c->r + OFF_THRUST, out.thrust, N_THRUST);
    c->i[OFF_SATURATED] = out.saturated;
    law_publish(c);
    c->time = t + h;
    return fmi2OK;
}

static fmi2Status model_directional(Instance* c, const fmi2ValueReference u[], size_t nu,
                                    const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]) {
    (void)u; (void)nu; (void)k; (void)nk; (void)dk; (void)du;
    fmu_error(c, "the law FMU provides no directional derivatives");
    return fmi2Error;
}
""")


def law_hooks(prefix: str) -> tuple[str, str, str]:
    """(includes, instance fields, hooks) of the law FMU's C for package ``prefix``.

    Parameters
    ----------
    prefix : str
        The package's C prefix.
    """
    p, P = prefix, prefix.upper()
    includes = f'#include "{p}.h"'
    fields = f"    {p}_state state;\n    {p}_params params;"
    hooks = _LAW_C.substitute(p=p, P=P)
    return includes, fields, hooks
