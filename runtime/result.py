"""Simulation results, shaped like ``scipy.integrate.solve_ivp``'s, and their files."""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .build import atomic_write

__all__ = ["Result", "STATUS", "NPZ_ARRAYS"]

#: Status codes: 0 reached the end, negative failed, positive stopped by a guard.
STATUS = {0: "success", -1: "integrator failure", 1: "pitch limit", 2: "non-finite state"}
#: Arrays every NPZ file holds.
NPZ_ARRAYS = ("t", "eta", "nu", "eta_des", "eta_des_dot", "eta_des_ddot", "tau", "tau_eta", "d",
              "theta_hat", "theta_true", "alpha_hat", "beta_hat", "V")


@dataclass
class Result:
    """Outcome of :func:`auvrac.runtime.simulate`.

    Attributes
    ----------
    t : ndarray (N,)
        Output times reached, s.
    y : ndarray (n_x, N)
        Closed-loop state (order in ``state_names``).
    status : int
        See :data:`STATUS`.
    message : str
    signals : dict of str to ndarray
        Named trajectories, time along the last axis: ``eta``, ``nu``, ``eta_des``
        (and its derivatives), ``theta_hat``, ``alpha_hat``, ``beta_hat``,
        ``tau``, ``tau_eta``, ``d``, ``e``, ``S``, ``V``, ``Delta`` ...
    stats : dict
        Solver statistics summed over the integrator calls (``nsteps``,
        ``nfevals``, ``njevals``, ``netfails``, ...), and ``wall_time`` in s.
    metadata : dict
        Scenario, versions, code hashes, true alpha and beta.
    state_names : list of str
    failure : dict or None
        ``{"t": ..., "state": ...}`` where the run stopped early.
    """

    t: np.ndarray
    y: np.ndarray
    status: int
    message: str
    signals: dict[str, np.ndarray]
    stats: dict
    metadata: dict
    state_names: list[str] = field(default_factory=list)
    failure: dict | None = None

    @property
    def success(self) -> bool:
        """True when the run reached the end time."""
        return self.status == 0

    @property
    def nfev(self) -> int:
        """Right-hand-side evaluations."""
        return int(self.stats.get("nfevals", 0))

    @property
    def njev(self) -> int:
        """Jacobian evaluations."""
        return int(self.stats.get("njevals", 0))

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; available: t, {', '.join(self.signals)}") from None

    def save(self, directory: str | os.PathLike, stem: str | None = None) -> dict[str, Path]:
        """Write ``{stem}.npz``, ``{stem}.json`` and ``{stem}.csv`` atomically.

        Parameters
        ----------
        directory : path
            Created if missing.
        stem : str, optional
            Defaults to the scenario's name.

        Returns
        -------
        dict
            ``{"npz": path, "json": path, "csv": path}``.
        """
        folder = Path(directory)
        folder.mkdir(parents=True, exist_ok=True)
        stem = stem or self.metadata["scenario"]["name"]
        paths = {"npz": folder / f"{stem}.npz", "json": folder / f"{stem}.json",
                 "csv": folder / f"{stem}.csv"}
        arrays = {"t": self.t, **{k: v for k, v in self.signals.items()}}
        missing = [k for k in NPZ_ARRAYS if k not in arrays]
        if missing:
            raise RuntimeError(f"result lacks arrays {missing}")
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{stem}.", suffix=".npz.tmp")
        try:
            with os.fdopen(fd, "wb") as handle:
                np.savez_compressed(handle, **arrays)
            os.replace(tmp, paths["npz"])
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        meta = {**self.metadata, "status": self.status, "status_text": STATUS[self.status],
                "message": self.message, "success": self.success, "stats": self.stats,
                "failure": self.failure, "state_names": self.state_names,
                "arrays": {k: list(np.shape(v)) for k, v in arrays.items()}}
        atomic_write(paths["json"], json.dumps(meta, indent=1, default=_json_default) + "\n")
        atomic_write(paths["csv"], self._csv())
        return paths

    def _csv(self) -> str:
        columns = [("t", self.t)]
        labels = ["x", "y", "z", "phi", "theta", "psi"]
        for name, unit_angle in (("eta", True), ("eta_des", True)):
            for i, label in enumerate(labels):
                values = self.signals[name][i]
                columns.append((f"{name}.{label}" + ("_deg" if i >= 3 else ""),
                                np.rad2deg(values) if i >= 3 and unit_angle else values))
        for name in ("tau", "d"):
            for i, label in enumerate(("X", "Y", "Z", "K", "M", "N")):
                columns.append((f"{name}.{label}", self.signals[name][i]))
        columns += [("alpha_hat", self.signals["alpha_hat"]), ("beta_hat", self.signals["beta_hat"]),
                    ("V", self.signals["V"])]
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        writer.writerow([c[0] for c in columns])
        for k in range(self.t.size):
            writer.writerow([f"{c[1][k]:.10g}" for c in columns])
        return buffer.getvalue()


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot serialise {type(value).__name__}")
