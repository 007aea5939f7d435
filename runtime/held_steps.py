"""Held commands: each output interval integrated by an explicit Runge-Kutta pair, its step size kept.

Where the actuator commands are held over each output interval (software in
the loop, a digital allocator), the input jumps at every output, and CVODES
starts again at each: at order 1, from a small first step, rebuilding its
Jacobian. Measured on Case II's SIL at 200 Hz: 10 steps, 19 RHS evaluations
and 6.3 Jacobian setups per 5 ms interval.

Within an interval the input is constant, and the shipped held loops are not
stiff at their rates (measured: one step per interval for case2-sampled in the
loop at 50-200 Hz, about two for case2-saturated at 20 Hz). So each interval is
integrated here by the Dormand-Prince 5(4) pair (Hairer, Norsett & Wanner,
Solving ODEs I, Table II.5.2), with error control in CVODES's norm (the
weighted RMS of the local error, weights rtol max(|x|, |x_new|) + atol), and
the step size the last interval ended with starts the next one. A step budget
per interval (:data:`STEPS_PER_INTERVAL`) catches a loop that turns stiff; the
caller then continues with BDF.

The stages and the error norm are one CasADi function (:func:`stepper`) that
calls the generated right-hand side; Python only accepts or rejects a step
and chooses the next step size (Hairer's controller, eq. II.4.13).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .evaluate import Bound

__all__ = ["STEPS_PER_INTERVAL", "OPTIONS", "stepper", "HeldStepper"]

#: Steps (accepted and rejected) per output interval before the interval is left to BDF.
STEPS_PER_INTERVAL = 200
#: What a result's metadata records of the method (``integrator.options.dopri``).
OPTIONS = {"solver": "auvrac.runtime.held_steps", "pair": "Dormand-Prince 5(4)",
           "error_norm": "weighted RMS, weights rtol max(|x|, |x_new|) + atol",
           "step_size": "carried from interval to interval", "steps_per_interval": STEPS_PER_INTERVAL}

# Dormand-Prince 5(4): nodes c, stage weights a (the last row is the 5th-order solution's weights)
# and the difference of those from the embedded 4th-order ones (Hairer, Norsett & Wanner, Table
# II.5.2). The 7th stage is the derivative at the new point (first same as last).
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_A = ((),
      (1 / 5,),
      (3 / 40, 9 / 40),
      (44 / 45, -56 / 15, 32 / 9),
      (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
      (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
      (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84))
_E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)
#: Step-size controller: safety factor, smallest and largest change per step, the error's exponent.
_SAFETY, _SHRINK, _GROW, _EXPONENT = 0.9, 0.2, 5.0, 1 / 5


def _combination(x: ca.MX, h: ca.MX, weights: tuple[float, ...], k: list[ca.MX]) -> ca.MX:
    """x + h sum_j weights_j k_j, the zero weights left out."""
    return x + h * sum((w * kj for w, kj in zip(weights, k, strict=True) if w != 0.0), ca.MX.zeros(x.shape))


def stepper(dae: ca.Function) -> ca.Function:
    """One Dormand-Prince step of ``dae``'s ODE: (t, h, x, k1, p, u, rtol, atol) -> (x_new, k_new, error).

    Parameters
    ----------
    dae : casadi.Function
        The closed loop's ``(t, x, z, p, u) -> (ode, ...)`` (no algebraic states).

    Returns
    -------
    casadi.Function
        ``x_new`` the 5th-order solution at t + h, ``k_new`` the derivative there, ``error`` the
        weighted RMS norm of the local error estimate, weights ``rtol max(|x|, |x_new|) + atol``
        (a step is accepted when it is <= 1).
    """
    nx = dae.size1_in("x")
    t, h, rtol, atol = (ca.MX.sym(name) for name in ("t", "h", "rtol", "atol"))
    x, k1 = ca.MX.sym("x", nx), ca.MX.sym("k1", nx)
    p, u = ca.MX.sym("p", dae.size1_in("p")), ca.MX.sym("u", dae.size1_in("u"))
    z = ca.MX(dae.size1_in("z"), 1)
    k = [k1]
    for i in range(1, 7):
        k.append(dae(t + _C[i] * h, _combination(x, h, _A[i], k), z, p, u)[0])
    x_new = _combination(x, h, _A[6], k[:6])
    local = _combination(ca.MX.zeros(nx), h, _E, k)
    weights = rtol * ca.fmax(ca.fabs(x), ca.fabs(x_new)) + atol
    error = ca.sqrt(ca.sumsqr(local / weights) / nx)
    return ca.Function("dormand_prince", [t, h, x, k1, p, u, rtol, atol], [x_new, k[6], error],
                       ["t", "h", "x", "k1", "p", "u", "rtol", "atol"], ["x_new", "k_new", "error"])


class HeldStepper:
    """Integrates the closed loop over one output interval at a time, carrying the step size.

    Parameters
    ----------
    dae : casadi.Function
        The closed loop's DAE function.
    rtol, atol : float
        The scenario's tolerances.
    """

    def __init__(self, dae: ca.Function, rtol: float, atol: float) -> None:
        self.step = Bound(stepper(dae), ["x_new", "k_new", "error"])
        self.rhs = Bound(dae, ["ode"])
        self.step.set("rtol", rtol)
        self.step.set("atol", atol)
        self.h = np.inf            # the step size the last interval ended with, s

    def interval(self, x0: np.ndarray, p: np.ndarray, u: np.ndarray, dt: float) -> tuple[np.ndarray | None, dict]:
        """The state after ``dt`` from ``x0`` under constant ``p`` and ``u``, and the work done.

        Parameters
        ----------
        x0 : ndarray
            The state at the interval's start (local time 0).
        p, u : ndarray
            The integrator's parameter [p; s] and the held input.
        dt : float
            The interval's length, s.

        Returns
        -------
        x : ndarray or None
            The state at ``dt``; None when :data:`STEPS_PER_INTERVAL` steps did not reach it
            (a stiff stretch or a state gone non-finite).
        stats : dict
            ``nsteps`` (accepted), ``netfails`` (rejected), ``nfevals``, as CVODES's.
        """
        step, rhs = self.step, self.rhs
        for bound in (step, rhs):
            bound.set("p", p)
            bound.set("u", u)
        rhs.set("t", 0.0)
        rhs.set("x", x0)
        rhs()
        x, k1 = step.args["x"], step.args["k1"]
        x[:] = x0
        k1[:] = rhs.res["ode"]
        t, h = 0.0, min(self.h, dt)                 # h: the controller's proposal
        accepted = rejected = 0
        while t < dt * (1 - 1e-12) and accepted + rejected < STEPS_PER_INTERVAL:
            taken = dt - t if t + h >= dt * (1 - 1e-12) else h    # the last step ends on dt
            step.set("t", t)
            step.set("h", taken)
            step()
            error = float(step.res["error"][0])
            if error <= 1.0:                        # (a NaN error is never accepted)
                accepted += 1
                t += taken
                x[:] = step.res["x_new"]
                k1[:] = step.res["k_new"]
                # a last step cut short to end on dt says nothing against the proposal
                h = max(taken * _factor(error), h if taken < h else 0.0)
            else:
                rejected += 1
                h = taken * min(1.0, _factor(error))
        stats = {"nsteps": accepted, "netfails": rejected, "nfevals": 1 + 6 * (accepted + rejected)}
        if t < dt * (1 - 1e-12):
            return None, stats
        self.h = h
        return x.copy(), stats


def _factor(error: float) -> float:
    """The step size's change after a step of weighted error ``error`` (Hairer, eq. II.4.13), clipped."""
    if not np.isfinite(error):
        return _SHRINK
    return min(_GROW, max(_SHRINK, _SAFETY * max(error, 1e-10) ** -_EXPONENT))
