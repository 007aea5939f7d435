"""An exported control law (`auvrac export`), built and stepped from Python through ctypes.

The same C the vehicle's computer runs; no CasADi in the loop.
"""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from auvrac.core.errors import CompilerNotFoundError, StaleCodeError

__all__ = ["Controller", "STATUS"]

#: Return codes of PREFIX_step.
STATUS = {0: "ok", -1: "non-finite input (state unchanged)", -2: "dt <= 0 or non-finite (state unchanged)",
          -3: "non-finite result (state unchanged)"}


class Controller:
    """The exported package in ``folder``, compiled into a shared library there.

    Parameters
    ----------
    folder : path
        What `auvrac export` wrote.
    compiler : str, optional
        C compiler (default ``$CC`` or ``cc``).

    Attributes
    ----------
    prefix : str
    manifest : dict
    """

    def __init__(self, folder: str | os.PathLike, compiler: str | None = None) -> None:
        folder = Path(folder)
        try:
            self.manifest = json.loads((folder / "manifest.json").read_text())
        except (OSError, ValueError):
            raise StaleCodeError(f"{folder} holds no exported package", "run `auvrac export` first") from None
        p = self.prefix = self.manifest["package"]
        self.n_theta = len(self.manifest["law"]["adapted"])
        library = folder / f"lib{p}.so"
        sources = [folder / f"{p}.c", folder / f"{p}_casadi.c", folder / f"{p}_params.c"]
        if not library.exists() or library.stat().st_mtime < max(s.stat().st_mtime for s in sources):
            cc = compiler or os.environ.get("CC") or "cc"
            if shutil.which(cc) is None:
                raise CompilerNotFoundError(f"no C compiler {cc!r} to build the exported package",
                                            "install one (gcc or clang) or set CC")
            subprocess.run([cc, "-O2", "-std=c99", "-fPIC", "-shared", *map(str, sources), "-o", str(library),
                            "-lm"], check=True, capture_output=True)
        self._lib = ctypes.CDLL(str(library))
        n, n_p = self.n_theta, self._size("p")
        self.actuator_names = list(self.manifest.get("actuators", {}).get("names", ["X", "Y", "Z", "K", "M", "N"]))
        m = len(self.actuator_names)
        self._n_p = n_p

        class Params(ctypes.Structure):
            _fields_ = [("p", ctypes.c_double * n_p), ("theta_hat0", ctypes.c_double * n),
                        ("alpha_hat0", ctypes.c_double), ("beta_hat0", ctypes.c_double),
                        ("allocation", ctypes.c_double * (6 * m)), ("forward", ctypes.c_double * m),
                        ("reverse", ctypes.c_double * m)]

        class State(ctypes.Structure):
            _fields_ = [("t", ctypes.c_double), ("theta_hat", ctypes.c_double * n), ("alpha_hat", ctypes.c_double),
                        ("beta_hat", ctypes.c_double)]

        class Measurement(ctypes.Structure):
            _fields_ = [("eta", ctypes.c_double * 6), ("nu", ctypes.c_double * 6), ("saturated", ctypes.c_double)]

        class Reference(ctypes.Structure):
            _fields_ = [("eta_des", ctypes.c_double * 6), ("eta_des_dot", ctypes.c_double * 6),
                        ("eta_des_ddot", ctypes.c_double * 6)]

        class Output(ctypes.Structure):
            _fields_ = [("tau", ctypes.c_double * 6), ("tau_eta", ctypes.c_double * 6),
                        ("thrust", ctypes.c_double * m), ("saturated", ctypes.c_int)]

        self._types = (Params, State, Measurement, Reference, Output)
        self.params = Params()
        getattr(self._lib, f"{p}_params_default")(ctypes.byref(self.params))
        self.state = State()
        self.reset()

    def _size(self, vector: str) -> int:
        from auvrac.core.layout import Layout

        return Layout.from_json(self.manifest["layouts"][vector]).size

    def reset(self) -> None:
        """``PREFIX_init``: t = 0, estimates at their initial values."""
        getattr(self._lib, f"{self.prefix}_init")(ctypes.byref(self.state), ctypes.byref(self.params))

    def set_parameters(self, p: np.ndarray) -> None:
        """Replace the law's parameter vector (layout ``p`` of the manifest)."""
        p = np.asarray(p, float)
        if p.size != self._n_p:
            raise ValueError(f"p has {p.size} entries, the law takes {self._n_p}")
        self.params.p[:] = p.tolist()

    def set_state(self, t: float, theta_hat: np.ndarray, alpha_hat: float, beta_hat: float) -> None:
        """Set the controller's state (s, SI, N m, N)."""
        self.state.t = t
        self.state.theta_hat[:] = np.asarray(theta_hat, float).tolist()
        self.state.alpha_hat, self.state.beta_hat = alpha_hat, beta_hat

    def step(self, eta, nu, eta_des, eta_des_dot, eta_des_ddot, dt: float, saturated: float = 0.0) -> dict:
        """One ``PREFIX_step``: tau now, then the estimates advance by ``dt`` (s).

        Returns
        -------
        dict
            ``status`` (0 ok, see :data:`STATUS`), ``tau`` and ``tau_eta`` (N, N m), ``thrust`` (the
            actuator forces, clipped to their limits) and ``saturated``.
        """
        _, _, Measurement, Reference, Output = self._types
        m = Measurement((ctypes.c_double * 6)(*eta), (ctypes.c_double * 6)(*nu), saturated)
        r = Reference((ctypes.c_double * 6)(*eta_des), (ctypes.c_double * 6)(*eta_des_dot),
                      (ctypes.c_double * 6)(*eta_des_ddot))
        out = Output()
        status = getattr(self._lib, f"{self.prefix}_step")(ctypes.byref(m), ctypes.byref(r), ctypes.byref(self.state),
                                                            ctypes.byref(self.params), ctypes.c_double(dt),
                                                            ctypes.byref(out))
        return {"status": int(status), "tau": np.array(out.tau[:]), "tau_eta": np.array(out.tau_eta[:]),
                "thrust": np.array(out.thrust[:]), "saturated": bool(out.saturated)}

    @property
    def theta_hat(self) -> np.ndarray:
        """Current estimates Theta_hat."""
        return np.array(self.state.theta_hat[:])
