"""An exported control law (`auvrac export`), built and stepped from Python through ctypes.

The same C the vehicle's computer runs; no CasADi in the loop. The package is
checked first (every file against the hash its manifest records,
:func:`auvrac.core.exported.read_package`), then compiled into a shared
library beside it, in double or in float (``-DPREFIX_FLOAT``). The ctypes
mirror of its structs is built from the manifest's description of them, so
it cannot disagree with the header.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from auvrac.core.errors import BuildError, CompilerNotFoundError
from auvrac.core.exported import read_package

__all__ = ["Controller", "STATUS", "PRECISIONS"]

#: Return codes of PREFIX_step.
STATUS = {0: "ok", -1: "non-finite input (state unchanged)", -2: "dt <= 0 or non-finite (state unchanged)",
          -3: "non-finite result (state unchanged)"}
#: The builds a package has: the C type of PREFIX_real, the compiler flag, the library's suffix.
PRECISIONS = {"double": (ctypes.c_double, [], ""), "float": (ctypes.c_float, ["-D{P}_FLOAT"], "_f32")}


def _ctypes(structs: list, real) -> dict:
    """ctypes classes of the manifest's structs ([[name, [[field, ctype, dims], ...]], ...], in order)."""
    out = {}
    for name, fields in structs:
        members = []
        for field, ctype, dims in fields:
            t = {"real": real, "int": ctypes.c_int}.get(ctype) or out[ctype]
            for d in reversed(dims):
                t = t * d
            members.append((field, t))
        out[name] = type(name, (ctypes.Structure,), {"_fields_": members})
    return out


class Controller:
    """The exported package in ``folder``, compiled into a shared library there.

    Parameters
    ----------
    folder : path
        What `auvrac export` wrote.
    compiler : str, optional
        C compiler (default ``$CC`` or ``cc``).
    precision : str
        ``"double"`` or ``"float"`` (the package built with ``-DPREFIX_FLOAT``).

    Attributes
    ----------
    prefix : str
    manifest : dict
    params, state : ctypes structures
        The package's ``PREFIX_params`` and ``PREFIX_state`` (fields by name, as in its header).

    Raises
    ------
    BadInputError, ForeignCodeError
        If ``folder`` holds no package, or one whose files differ from what was exported.
    CompilerNotFoundError, BuildError
    """

    def __init__(self, folder: str | os.PathLike, compiler: str | None = None, precision: str = "double") -> None:
        folder = Path(folder)
        if precision not in PRECISIONS:
            raise ValueError(f"precision {precision!r}: use one of {', '.join(PRECISIONS)}")
        self.manifest = read_package(folder)
        p = self.prefix = self.manifest["package"]
        self.precision = precision
        real, flags, suffix = PRECISIONS[precision]
        self._real = real
        self.n_theta = len(self.manifest["law"]["adapted"])
        library = folder / f"lib{p}{suffix}.so"
        sources = [folder / f"{p}.c", folder / f"{p}_casadi.c", folder / f"{p}_params.c"]
        if not library.exists() or library.stat().st_mtime < max(s.stat().st_mtime for s in sources):
            self._build(library, sources, [f.replace("{P}", p.upper()) for f in flags], compiler)
        self._lib = ctypes.CDLL(str(library))
        self._types = _ctypes(self.manifest["structs"], real)
        self.actuator_names = list(self.manifest["actuators"]["names"])
        self.params = self._types["params"]()
        getattr(self._lib, f"{p}_params_default")(ctypes.byref(self.params))
        self.state = self._types["state"]()
        self.reset()

    @staticmethod
    def _build(library: Path, sources: list, flags: list, compiler: str | None) -> None:
        cc = compiler or os.environ.get("CC") or "cc"
        if shutil.which(cc) is None:
            raise CompilerNotFoundError(f"no C compiler {cc!r} to build the exported package",
                                        "install one (gcc or clang) or set CC")
        proc = subprocess.run([cc, "-O2", "-std=c99", "-fPIC", "-shared", *flags, *map(str, sources), "-o",
                               str(library), "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            raise BuildError(f"the exported package does not compile: {proc.stderr.strip()[-2000:]}",
                             "export it again; report it if a fresh export does not compile")

    def reset(self) -> None:
        """``PREFIX_init``: t = 0, estimates at their initial values, last command 0."""
        getattr(self._lib, f"{self.prefix}_init")(ctypes.byref(self.state), ctypes.byref(self.params))

    def parameter_vector(self) -> np.ndarray:
        """The gains as the law's flat vector (layout ``p`` of the manifest): ``PREFIX_gains_to_vector``."""
        from auvrac.core.layout import Layout

        v = (self._real * Layout.from_json(self.manifest["layouts"]["p"]).size)()
        getattr(self._lib, f"{self.prefix}_gains_to_vector")(ctypes.byref(self.params.gains), v)
        return np.array(v[:])

    def set_parameters(self, p: np.ndarray) -> None:
        """Replace the gains from the law's flat vector (``PREFIX_gains_from_vector``).

        Parameters
        ----------
        p : ndarray
            In the layout ``p`` of the manifest.

        Raises
        ------
        ValueError
            For a vector of another size (nothing changes).
        """
        from auvrac.core.layout import Layout

        p = np.asarray(p, float).ravel()
        size = Layout.from_json(self.manifest["layouts"]["p"]).size
        if p.size != size:
            raise ValueError(f"p has {p.size} entries, the law takes {size}")
        getattr(self._lib, f"{self.prefix}_gains_from_vector")((self._real * size)(*p), ctypes.byref(self.params.gains))

    def set_state(self, t: float, theta_hat: np.ndarray, alpha_hat: float, beta_hat: float) -> None:
        """Set the controller's state (s, SI, N m, N); the next step is then a first one (Euler).

        Parameters
        ----------
        t : float
            Time since the controller started, s.
        theta_hat : ndarray
        alpha_hat, beta_hat : float
        """
        self.state.t = t
        self.state.theta_hat[:] = np.asarray(theta_hat, float).tolist()
        self.state.alpha_hat, self.state.beta_hat = alpha_hat, beta_hat
        self.state.steps = 0

    def step(self, eta, nu, eta_des, eta_des_dot, eta_des_ddot, dt: float, saturated: float = 0.0) -> dict:
        """One ``PREFIX_step``: tau now, then the estimates advance by ``dt`` (s).

        Parameters
        ----------
        eta, nu : array (6,)
            Measured pose (m, rad) and body velocities (m/s, rad/s).
        eta_des, eta_des_dot, eta_des_ddot : array (6,)
            The reference and its two derivatives.
        dt : float
            Sampling period, s.
        saturated : float
            1 while the actuators cannot produce the last command (anti-windup laws).

        Returns
        -------
        dict
            ``status`` (0 ok, see :data:`STATUS`), ``tau`` and ``tau_eta`` (N, N m), ``thrust`` (the
            actuator forces, clipped to their limits) and ``saturated``.
        """
        T = self._types
        r6 = self._six
        m = T["measurement"](r6(eta), r6(nu), saturated)
        r = T["reference"](r6(eta_des), r6(eta_des_dot), r6(eta_des_ddot))
        out = T["output"]()
        status = getattr(self._lib, f"{self.prefix}_step")(ctypes.byref(m), ctypes.byref(r), ctypes.byref(self.state),
                                                            ctypes.byref(self.params), self._real(dt),
                                                            ctypes.byref(out))
        return {"status": int(status), "tau": np.array(out.tau[:]), "tau_eta": np.array(out.tau_eta[:]),
                "thrust": np.array(out.thrust[:]), "saturated": bool(out.saturated)}

    def _six(self, v) -> ctypes.Array:
        """Six reals of the package's precision (copied from a NumPy array of that precision)."""
        with np.errstate(over="ignore"):          # a double beyond float's range is inf, as a C cast gives
            arr = np.ascontiguousarray(v, dtype=np.float32 if self._real is ctypes.c_float else np.float64)
        if arr.shape != (6,):
            raise ValueError(f"expected six numbers, got an array of shape {arr.shape}")
        return (self._real * 6).from_buffer_copy(arr)

    def reference_start(self, eta0, setpoint, omega=None, zeta=None) -> None:
        """``PREFIX_reference_init``: the package's reference filter at rest at ``eta0``, heading for ``setpoint``.

        Parameters
        ----------
        eta0, setpoint : array (6,)
            Pose to start from and the set-point, m and rad.
        omega, zeta : array (6,), optional
            Bandwidth (rad/s) and damping ratio per axis (default: ``PREFIX_reference_params_default``,
            the scenario's).
        """
        p = self.prefix
        self.filter = self._types["reference_filter"]()
        getattr(self._lib, f"{p}_reference_params_default")(ctypes.byref(self.filter))
        if omega is not None:
            self.filter.omega[:] = np.asarray(omega, float).tolist()
        if zeta is not None:
            self.filter.zeta[:] = np.asarray(zeta, float).tolist()
        getattr(self._lib, f"{p}_reference_init")(ctypes.byref(self.filter), self._six(eta0), self._six(setpoint))

    def reference_step(self, dt: float) -> dict:
        """``PREFIX_reference_step``: the reference now, then the filter advances by ``dt`` (s, RK4).

        Returns
        -------
        dict
            ``status`` (0 ok), ``eta_des``, ``eta_des_dot``, ``eta_des_ddot`` (m, rad and their rates)
            at the filter's state before the step.
        """
        out = self._types["reference"]()
        status = getattr(self._lib, f"{self.prefix}_reference_step")(ctypes.byref(self.filter), self._real(dt),
                                                                      ctypes.byref(out))
        return {"status": int(status), "eta_des": np.array(out.eta_des[:]),
                "eta_des_dot": np.array(out.eta_des_dot[:]), "eta_des_ddot": np.array(out.eta_des_ddot[:])}

    @property
    def theta_hat(self) -> np.ndarray:
        """Current estimates Theta_hat."""
        return np.array(self.state.theta_hat[:])
