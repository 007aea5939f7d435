"""The identified vehicle file (core/vehicle_writer.py): values written in the base's own units
(primed for nps-auv2), comments and other tables kept, [unchecked] merged, and refusals."""

from __future__ import annotations

import pytest

from auvrac.core.errors import BadInputError
from auvrac.core.vehicle import load_vehicle
from auvrac.core.vehicle_writer import write_vehicle_edit


def test_a_primed_file_gets_primed_values_and_keeps_its_comments(tmp_path):
    v = load_vehicle("nps-auv2")
    values = {"Y_vdot": v.added_mass["Y_vdot"] * 1.1, "X_u|u|": v.damping["X_u|u|"] * 0.9, "Cd_y": 0.55,
              "Y_pdot": v.added_mass["Y_pdot"] * 2}
    out = write_vehicle_edit(v, tmp_path / "nps-id.toml", "nps-id", "from a log", values, {"Y_vdot": "+-1 %"},
                             {"N_ur": "not excited", "Cd_z": "not excited"})
    w = load_vehicle(out)
    got = w.nominal_values()
    for k, x in values.items():
        assert got[k] == pytest.approx(x, rel=1e-5), k
    assert w.name == "nps-id" and w.source == "from a log"
    assert "N_ur" in w.unchecked and "cross_flow.Cd_z" in w.unchecked
    assert "X_u|u|" not in w.unchecked and "X_vv" in w.unchecked   # identified: checked
    text = out.read_text()
    assert "Y_vdot = -0.0605    # +-1 %" in text                       # primed: -5.5e-2 x 1.1
    assert "# Munk moment, destabilising" in text and "[actuators]" in text
    assert got["N_ur"] == v.nominal_values()["N_ur"] and w.mass == v.mass


def test_a_dimensional_file_and_refusals(tmp_path):
    v = load_vehicle("remus100")
    out = write_vehicle_edit(v, tmp_path / "r.toml", "r", "x", {"N_rdot": -3.6}, {}, {})
    assert load_vehicle(out).added_mass["N_rdot"] == pytest.approx(-3.6, rel=1e-6)
    with pytest.raises(BadInputError, match="Y_uv are not written in"):
        write_vehicle_edit(v, tmp_path / "s.toml", "s", "x", {"Y_uv": 1.0}, {}, {})
    assert not (tmp_path / "s.toml").exists() and not list(tmp_path.glob(".*"))
