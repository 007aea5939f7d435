"""Simulation results, shaped like ``scipy.integrate.solve_ivp``'s, and their files.

Signals come in groups computed when first asked for: the state's blocks and
the forces and errors at once, the diagnostics (true M_eta and its rate, the
lumped uncertainty, the regressor, accelerations) and the Lyapunov
quantities (V, the claimed bound, the terms of the integrated inequality)
from generated functions when a signal of theirs is read or the result is
saved.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from auvrac.core.errors import OutputPathError

from .build import atomic_write_many
from .result_dataset import json_default, to_dataset

__all__ = ["Result", "STATUS", "NPZ_ARRAYS", "result_paths"]

#: Status codes: 0 reached the end, negative failed or interrupted, positive stopped by a guard.
STATUS = {0: "success", -1: "integrator failure", -2: "interrupted", 1: "pitch limit", 2: "non-finite state",
          3: "attitude diverged", 4: "implausible magnitude"}
#: Arrays every NPZ file holds.
NPZ_ARRAYS = ("t", "eta", "nu", "eta_des", "eta_des_dot", "eta_des_ddot", "tau", "tau_eta", "d",
              "theta_hat", "theta_true", "alpha_hat", "beta_hat", "V")
#: Units of the CSV columns (angles in degrees there, everything else SI).
CSV_UNITS = {"t": "s", "eta": ("m", "m", "m", "deg", "deg", "deg"), "tau": ("N", "N", "N", "N m", "N m", "N m")}


def result_paths(directory: str | os.PathLike, stem: str) -> dict[str, Path]:
    """The files :meth:`Result.save` writes for ``stem`` in ``directory``.

    Parameters
    ----------
    directory : path
    stem : str
    """
    folder = Path(directory)
    return {"nc": folder / f"{stem}.nc", "npz": folder / f"{stem}.npz", "json": folder / f"{stem}.json",
            "csv": folder / f"{stem}.csv"}


@dataclass
class Result:
    """Outcome of :func:`auvrac.runtime.simulate.simulate`.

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
        (and its derivatives), ``theta_hat``, ``alpha_hat``, ``beta_hat``, ``tau``,
        ``tau_eta``, ``d``, ``e``, ``S``; on demand ``V``, ``bound``, ``Delta``,
        ``M_eta`` ... (see :meth:`available`).
    stats : dict
        Solver statistics summed over the integrator calls (``nsteps``,
        ``nfevals``, ``njevals``, ``netfails``, ...), and ``wall_time`` in s.
    metadata : dict
        Scenario, versions, code hashes; ``alpha_true`` and ``beta_true`` once measured
        (when a diagnostic or Lyapunov signal is first read, or the result saved).
    state_names : list of str
    failure : dict or None
        ``{"t": ..., "state": ..., "status": ...}`` where the run stopped early.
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
    lazy: dict[str, Callable[[Result], dict]] = field(default_factory=dict, repr=False)
    """Signal name -> function computing its group (and adding it to ``signals``)."""

    @property
    def success(self) -> bool:
        """True when the run reached the end time."""
        return self.status == 0

    @property
    def status_text(self) -> str:
        """The status's name (see :data:`STATUS`)."""
        return STATUS[self.status]

    @property
    def nfev(self) -> int:
        """Right-hand-side evaluations."""
        return int(self.stats.get("nfevals", 0))

    @property
    def njev(self) -> int:
        """Jacobian evaluations."""
        return int(self.stats.get("njevals", 0))

    def available(self) -> list[str]:
        """Names of every signal, computed or on demand."""
        return ["t", *self.signals, *[k for k in self.lazy if k not in self.signals]]

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        if name not in self.signals and name in self.lazy:
            self.signals.update(self.lazy[name](self))
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; available: {', '.join(self.available())}") from None

    def compute_all(self) -> None:
        """Compute every on-demand signal."""
        for name in list(self.lazy):
            self[name]

    def __getstate__(self):
        self.compute_all()
        state = dict(self.__dict__)
        state["lazy"] = {}
        return state

    def save(self, directory: str | os.PathLike, stem: str | None = None,
             overwrite: bool = False) -> dict[str, Path]:
        """Write ``{stem}.nc``, ``{stem}.npz``, ``{stem}.json`` and ``{stem}.csv`` atomically, all or none.

        ``.nc`` is the result (:mod:`~auvrac.runtime.result_dataset`; :func:`auvrac.load_result`
        reads it back exactly), ``.csv`` a flat export for spreadsheets; ``.npz`` and ``.json``
        are the format of auvrac 0.3, kept for the readers written against it.

        Parameters
        ----------
        directory : path
            Created if missing.
        stem : str, optional
            Defaults to the scenario's name.
        overwrite : bool
            Replace existing files of the same stem (otherwise that is an error).

        Returns
        -------
        dict
            ``{"nc": path, "npz": path, "json": path, "csv": path}``.

        Raises
        ------
        OutputPathError
            If a file of that stem exists and ``overwrite`` is False, or the folder
            cannot be written.
        """
        stem = stem or self.metadata["scenario"]["name"]
        paths = result_paths(directory, stem)
        existing = [str(p) for p in paths.values() if p.exists()]
        if existing and not overwrite:
            raise OutputPathError(f"{', '.join(existing)} exist already",
                                  "pass overwrite=True (--overwrite) or write elsewhere (--out)")
        self.compute_all()
        arrays = {"t": self.t, **self.signals}
        missing = [k for k in NPZ_ARRAYS if k not in arrays]
        if missing:
            raise RuntimeError(f"result lacks arrays {missing}")
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        meta = {**self.metadata, "status": self.status, "status_text": STATUS[self.status],
                "message": self.message, "success": self.success, "stats": self.stats,
                "failure": self.failure, "state_names": self.state_names,
                "arrays": {k: list(np.shape(v)) for k, v in arrays.items()},
                "csv_units": "t in s; eta and eta_des: x, y, z in m, angles in deg (columns *_deg); "
                             "tau and d: X, Y, Z in N, K, M, N in N m; alpha_hat in N m, beta_hat in N, V in J"}
        dataset = io.BytesIO()
        ds = to_dataset(self)
        ds.to_netcdf(dataset, engine="h5netcdf",                      # compressed, lossless
                     encoding={name: {"zlib": True, "complevel": 1} for name in ds.data_vars})
        # the files together or none (a full disk leaves no half set and no temporary)
        atomic_write_many({paths["nc"]: dataset.getvalue(), paths["npz"]: buffer.getvalue(),
                           paths["json"]: (json.dumps(meta, indent=1, default=json_default) + "\n").encode(),
                           paths["csv"]: self._csv().encode()})
        return paths

    def _csv(self) -> str:
        columns = [("t", self.t)]
        labels = ["x", "y", "z", "phi", "theta", "psi"]
        for name in ("eta", "eta_des"):
            for i, label in enumerate(labels):
                values = self[name][i]
                columns.append((f"{name}.{label}" + ("_deg" if i >= 3 else ""),
                                np.rad2deg(values) if i >= 3 else values))
        for name in ("tau", "d"):
            for i, label in enumerate(("X", "Y", "Z", "K", "M", "N")):
                columns.append((f"{name}.{label}", self[name][i]))
        columns += [("alpha_hat", self["alpha_hat"]), ("beta_hat", self["beta_hat"]), ("V", self["V"])]
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        writer.writerow([c[0] for c in columns])
        for k in range(self.t.size):
            writer.writerow([f"{c[1][k]:.17g}" for c in columns])
        return buffer.getvalue()
