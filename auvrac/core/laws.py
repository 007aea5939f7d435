"""The registry of controller laws and of their scalar gains, shared by every stage.

One entry per law: its name, what it is, where it is declared (a function in
:mod:`auvrac.derive.controllers`, or any importable ``module:function``),
the options passed to that declaration, and what the law needs from a
scenario. The command line, scenario files, the reproduction and the
verifier read this table; the law's mathematics lives only in its
declaration, and what the runtime needs to know of it (its estimates, dead
zones, whether it has beta_hat) is written by derive into the generated
code's manifest.

Adding a law: write its declaration ``declare(sig, errata=(), **options) ->
ControllerLaw`` and :func:`register` a :class:`LawInfo` for it; nothing in
the runtime changes (see the README's architecture section).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .errors import BadInputError

__all__ = ["Gain", "GAINS", "LawInfo", "LAWS", "register", "law_info", "law_names", "gain"]


@dataclass(frozen=True)
class Gain:
    """A scalar gain of the laws.

    Attributes
    ----------
    key : str
        Its name in scenario files and in the generated parameter vector (``gain.<key>``).
    signal : str
        The attribute of :class:`auvrac.derive.controllers.Signals` that stands for it.
    unit : str
    description : str
    """

    key: str
    signal: str
    unit: str
    description: str


#: Every scalar gain a law may use, in the order of the generated parameter vector.
GAINS = (
    Gain("gamma_alpha", "gamma_a", "1/(N m)", "adaptation gain of alpha_hat (paper eq. 10)"),
    Gain("gamma_beta", "gamma_b", "1/(N m)", "adaptation gain of beta_hat (paper eq. 23)"),
    Gain("rho", "rho", "(m/s)/N", "attenuation level of Theorem 1, tau_s = S/(2 rho) (eq. 8)"),
    Gain("delta", "delta", "W", "c(t) = delta exp(-sigma t) (eq. 7, corrected)"),
    Gain("sigma", "sigma", "1/s", "decay rate of c(t)"),
    Gain("c_min", "c_min", "W", "floor of c(t) = delta exp(-sigma t) + c_min, for a law sampled on a vehicle's "
         "computer (the laws with -floor): the robust gain stays <= beta_hat^2 / c_min"),
    Gain("epsilon", "epsilon", "m and rad", "dead-zone radius on ||e|| (Remark 5)"),
    Gain("dead_zone_width", "width", "m and rad", "width of the C^1 dead-zone transition"),
    Gain("projection_width", "proj_eps", "-", "boundary layer of the Theta_hat projection, as a fraction of "
         "each half-width of the box (the estimate may leave the box by this much)"),
)


def gain(key: str) -> Gain:
    """The gain called ``key``.

    Parameters
    ----------
    key : str
    """
    for g in GAINS:
        if g.key == key:
            return g
    raise BadInputError(f"no gain {key!r}", f"use one of {', '.join(g.key for g in GAINS)}")


@dataclass(frozen=True)
class LawInfo:
    """A registered controller law.

    Attributes
    ----------
    name : str
        As written in scenario files and on the command line (``remark5``).
    description : str
    declaration : str
        ``module:function`` of its declaration; a bare function name means
        :mod:`auvrac.derive.controllers`.
    options : dict
        Keyword arguments passed to the declaration.
    gains : tuple of str
        Gain keys a scenario must give for it (others default to 1 and are unused).
    errata : tuple of str
        Printed errata of the paper that ``auvrac verify --as-printed`` checks for it.
    verify_by_default : bool
        Whether plain ``auvrac verify`` checks it.
    """

    name: str
    description: str
    declaration: str
    options: dict = field(default_factory=dict)
    gains: tuple[str, ...] = ()
    errata: tuple[str, ...] = ()
    verify_by_default: bool = False

    @property
    def bundle_suffix(self) -> str:
        """The suffix of its closed-loop bundle's name (``remark5_alpha_dz``)."""
        return "".join(ch if ch.isalnum() else "_" for ch in self.name)


_BASE = ("gamma_alpha", "delta", "sigma")
_ALL_ERRATA = ("S_r", "c_constant", "tau_s_sign", "gamma_update")

#: The registered laws by name.
LAWS: dict[str, LawInfo] = {}


def register(info: LawInfo) -> LawInfo:
    """Add a law to the registry (a name may be registered once).

    Parameters
    ----------
    info : LawInfo

    Returns
    -------
    LawInfo
    """
    if info.name in LAWS and LAWS[info.name] != info:
        raise BadInputError(f"a law called {info.name!r} is already registered", "choose another name")
    unknown = [g for g in info.gains if g not in {x.key for x in GAINS}]
    if unknown:
        raise BadInputError(f"law {info.name!r} names unknown gains {unknown}",
                            f"use gains of {', '.join(x.key for x in GAINS)}")
    LAWS[info.name] = info
    return info


for _info in (
    LawInfo("theorem1", "Theorem 1, adaptive H-infinity control (d in L2), paper eq. 6-10", "theorem1",
            gains=(*_BASE, "rho"), errata=_ALL_ERRATA, verify_by_default=True),
    LawInfo("theorem2", "Theorem 2, robust adaptive control (bounded perturbations), eq. 22-23", "theorem2",
            gains=(*_BASE, "gamma_beta"), errata=("S_r", "c_constant", "gamma_update"), verify_by_default=True),
    LawInfo("remark5", "Remark 5, Theorem 2 with a dead zone on beta_hat, eq. 29", "remark5",
            gains=(*_BASE, "gamma_beta", "epsilon", "dead_zone_width"),
            errata=("S_r", "c_constant", "gamma_update"), verify_by_default=True),
    LawInfo("theorem2-alpha-dz", "Theorem 2 with a dead zone on alpha_hat too", "theorem2",
            {"dead_zone_alpha": True}, (*_BASE, "gamma_beta", "epsilon", "dead_zone_width")),
    LawInfo("remark5-alpha-dz", "Remark 5 with a dead zone on alpha_hat too", "remark5",
            {"dead_zone_alpha": True}, (*_BASE, "gamma_beta", "epsilon", "dead_zone_width")),
    LawInfo("theorem2-aw", "Theorem 2 with anti-windup: alpha_hat and beta_hat frozen while the actuators "
            "cannot produce the commanded force", "theorem2", {"anti_windup": True}, (*_BASE, "gamma_beta")),
    LawInfo("theorem2-proj", "Theorem 2 with Theta_hat projected onto a box", "theorem2", {"projection": True},
            (*_BASE, "gamma_beta", "projection_width")),
    LawInfo("remark5-awp", "Remark 5 with anti-windup and Theta_hat projected onto a box", "remark5",
            {"anti_windup": True, "projection": True},
            (*_BASE, "gamma_beta", "epsilon", "dead_zone_width", "projection_width")),
    # Baselines (derive/baselines.py): no claim of their own; `auvrac verify` shows what they lack.
    LawInfo("computed-torque", "Baseline: computed torque (feedback linearisation) with the nominal model",
            "auvrac.derive.baselines:computed_torque", {}, ()),
    LawInfo("slotine-li", "Baseline: Slotine-Li adaptive control", "auvrac.derive.baselines:slotine_li", {}, ()),
    LawInfo("slotine-li-robust", "Baseline: Slotine-Li with the Theorem 2 robust term",
            "auvrac.derive.baselines:slotine_li", {"robust": True}, ("gamma_beta", "delta", "sigma")),
    LawInfo("pd-gravity", "Baseline: PD in the earth frame with gravity compensation, tau_eta = K (e + e_dot) "
            "+ g_eta", "auvrac.derive.baselines:pd_gravity", {}, ()),
    LawInfo("lqr", "Baseline: LQR on the model linearised at the set-point, with gravity compensation "
            "(scenario keys lqr_Q, lqr_R)", "auvrac.derive.baselines:lqr", {}, ()),
    LawInfo("remark5-aw", "Remark 5 with anti-windup: alpha_hat and beta_hat frozen while the actuators "
            "cannot produce the commanded force", "remark5", {"anti_windup": True},
            (*_BASE, "gamma_beta", "epsilon", "dead_zone_width")),
    LawInfo("theorem2-floor", "Theorem 2 with a floor on c(t), for a law sampled on a vehicle's computer (an "
            "ultimate bound of size c_min)", "theorem2", {"c_floor": True}, (*_BASE, "gamma_beta", "c_min")),
    LawInfo("remark5-floor", "Remark 5 with a floor on c(t), for a law sampled on a vehicle's computer",
            "remark5", {"c_floor": True}, (*_BASE, "gamma_beta", "epsilon", "dead_zone_width", "c_min")),
    LawInfo("remark5-aw-floor", "Remark 5 with anti-windup and a floor on c(t), for a sampled, saturated loop",
            "remark5", {"anti_windup": True, "c_floor": True},
            (*_BASE, "gamma_beta", "epsilon", "dead_zone_width", "c_min")),
):
    register(_info)


def law_info(name: str) -> LawInfo:
    """The registered law called ``name``.

    Raises
    ------
    BadInputError
        Naming the registered laws.

    Parameters
    ----------
    name : str
    """
    try:
        return LAWS[name]
    except KeyError:
        raise BadInputError(f"unknown controller law {name!r}",
                            f"use one of {', '.join(LAWS)}") from None


def law_names() -> list[str]:
    """Names of the registered laws."""
    return list(LAWS)
