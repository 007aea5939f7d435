"""Logs for identification (runtime/logs.py): a CSV with stated units reads back as SI, actuator
columns become tau through the vehicle's B, and every kind of bad log is refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from auvrac.core.errors import BadInputError
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.logs import read_log

_STATE = ["x_m", "y_m", "z_m", "phi_deg", "theta_deg", "psi_deg", "u_m/s", "v_m/s", "w_m/s", "p_deg/s", "q_rad/s",
          "r_rad/s"]
_FORCE = ["X_N", "Y_N", "Z_N", "K_Nm", "M_Nm", "N_Nm"]


def _write(path, header, rows) -> None:
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(f"{v:.17g}" for v in r) for r in rows) + "\n")


def _rows(n=50, dt=0.1, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    return t, rng.normal(size=(n, 18))


def test_a_csv_with_stated_units_reads_as_si(tmp_path):
    t, values = _rows()
    _write(tmp_path / "log.csv", ["t_s", *_STATE, *_FORCE], np.c_[t, values])
    log = read_log(tmp_path / "log.csv")
    np.testing.assert_allclose(log.t, t)
    np.testing.assert_allclose(log.eta[:3], values[:, :3].T)
    np.testing.assert_allclose(log.eta[3:], np.deg2rad(values[:, 3:6].T))
    np.testing.assert_allclose(log.nu[3], np.deg2rad(values[:, 9]))                 # p in deg/s
    np.testing.assert_allclose(log.nu[4:], values[:, 10:12].T)                     # q, r in rad/s
    np.testing.assert_allclose(log.tau, values[:, 12:].T)
    assert len(log.sha256) == 64


def test_actuator_columns_become_tau_through_b(tmp_path):
    v = load_vehicle("bluerov2-heavy")
    t, values = _rows()
    names = list(v.actuators.names)
    f = np.random.default_rng(3).normal(size=(t.size, len(names)))
    _write(tmp_path / "log.csv", ["t_s", *_STATE, *(f"f_{a}_N" for a in names)], np.c_[t, values[:, :12], f])
    log = read_log(tmp_path / "log.csv", v)
    np.testing.assert_allclose(log.tau, v.actuator_matrix() @ f.T, rtol=1e-12)
    _write(tmp_path / "short.csv", ["t_s", *_STATE, *(f"f_{a}_N" for a in names[:-1])], np.c_[t, values[:, :12],
                                                                                            f[:, :-1]])
    with pytest.raises(BadInputError, match=f"actuator column f_{names[-1]}_N"):
        read_log(tmp_path / "short.csv", v)


@pytest.mark.parametrize("change, message", [
    (lambda h, r: (["t", *h[1:]], r), "column 't' states no unit"),
    (lambda h, r: ([*h[:4], "phi_grad", *h[5:]], r), "column 'phi_grad' is in 'grad'"),
    (lambda h, r: ([x for x in h if x != "w_m/s"], np.delete(r, 9, axis=1)), "no column w_m/s"),
    (lambda h, r: (h, np.r_[r[:10], r[9:10], r[11:]]), "time does not increase at t = 0.9 s"),
    (lambda h, r: (h, np.r_[r[:10], r[12:]]), "a step of 0.3 s at t = 0.9 s"),
    (lambda h, r: (h, np.where(np.arange(r.shape[1]) == 5, np.nan, r)), "is not finite at t = 0 s"),
])
def test_a_bad_log_is_refused_by_name(tmp_path, change, message):
    t, values = _rows()
    header, rows = change(["t_s", *_STATE, *_FORCE], np.c_[t, values])
    _write(tmp_path / "bad.csv", header, rows)
    with pytest.raises(BadInputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_log(tmp_path / "bad.csv")


def test_missing_files_and_other_formats_are_refused(tmp_path):
    with pytest.raises(BadInputError, match="does not exist"):
        read_log(tmp_path / "none.csv")
    (tmp_path / "log.txt").write_text("x")
    with pytest.raises(BadInputError, match="logs are .nc or .npz"):
        read_log(tmp_path / "log.txt")
    (tmp_path / "text.csv").write_text("t_s,x_m\n0,a\n")
    with pytest.raises(BadInputError, match="not a number"):
        read_log(tmp_path / "text.csv")
