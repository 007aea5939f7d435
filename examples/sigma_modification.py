"""A controller of one's own for `auvrac verify --file`: Theorem 2 with sigma-modification.

    auvrac verify --file examples/sigma_modification.py

The update law Theta_hat_dot = Gamma (zeta^T S - sigma_theta Theta_hat) (Ioannou
and Sun 1996, sec. 8.4) keeps Theta_hat bounded without persistent excitation,
at a price in the bound: with Theta_tilde = Theta - Theta_hat,

    sigma_theta Theta_tilde^T Theta_hat = -sigma_theta/2 ||Theta_tilde||^2
        + sigma_theta/2 ||Theta||^2 - sigma_theta/2 ||Theta_tilde - Theta||^2,

so U_dot <= -e^T K e - e_dot^T K e_dot + 2 c(t) - sigma_theta/2 ||Theta_tilde||^2
+ sigma_theta/2 ||Theta||^2: no longer a convergence result, ultimate
boundedness instead. The file declares the law and that bound; the verifier
checks it like the shipped ones.

A file for `--file` defines ``declare(sig) -> ControllerLaw`` (``sig`` are the
abstract signals of auvrac.derive.controllers) and may define ``NAME``.
"""

import dataclasses

import sympy as sp

from auvrac.derive.controllers import theorem2
from auvrac.derive.lemmas import completing_square

NAME = "theorem2-sigma-modification"
sigma_theta = sp.Symbol("sigma_theta", positive=True)


def declare(sig):
    base = theorem2(sig)
    modified = sig.Gamma * (sig.zeta.T * base.S - sigma_theta * sig.Theta_hat)

    def claim(law, plant):
        th_t = plant.Theta - sig.Theta_hat
        bound = -sigma_theta / 2 * (th_t.T * th_t)[0] + sigma_theta / 2 * (plant.Theta.T * plant.Theta)[0]
        return bound, [completing_square(th_t - plant.Theta, sigma_theta / 2, "sigma_theta > 0")]

    return dataclasses.replace(base, name=NAME, description="Theorem 2 with sigma-modification",
                               Theta_hat_dot=modified, claim_extra=claim)
