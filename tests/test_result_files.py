"""One result format: a run saved as netCDF loads back as the Result simulate returned (every
array bit for bit), a campaign's dataset uses the same names and units, the old NPZ + JSON pair
still loads, and every figure of the set is drawn, opens and shows the run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auvrac.app.cli import main
from auvrac.runtime.result_dataset import SIGNAL_UNITS, to_dataset
from auvrac.runtime.result_files import load_result
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]


def _same(r, q) -> None:
    assert set(r.signals) == set(q.signals)
    for name, value in r.signals.items():
        assert q.signals[name].shape == value.shape and q.signals[name].dtype == value.dtype, name
        np.testing.assert_array_equal(q.signals[name], value, err_msg=name)
    np.testing.assert_array_equal(q.t, r.t)
    np.testing.assert_array_equal(q.y, r.y)
    assert (q.status, q.message, q.state_names, q.stats, q.failure) == \
        (r.status, r.message, r.state_names, r.stats, r.failure)
    assert q.metadata == json.loads(json.dumps(r.metadata, default=lambda v: np.asarray(v).tolist()))


def _shipped() -> list[str]:
    from auvrac.runtime.scenario import shipped_scenarios

    return sorted(shipped_scenarios())


@pytest.mark.parametrize("name", _shipped())
def test_a_saved_run_loads_back_exactly(ensured, tmp_path, name):
    """Every shipped scenario's result (4 s of it, on its own output grid)."""
    sc = ensured(load_scenario(name))
    step = sc.simulation.output_step
    r = simulate(sc.replace_run(duration=max(4.0 // step, 2) * step))
    paths = r.save(tmp_path)
    _same(r, load_result(paths["nc"]))
    old = load_result(paths["npz"])                      # the format of auvrac 0.3 still reads
    np.testing.assert_array_equal(old["eta"], r["eta"])
    assert old.message == r.message


def test_the_file_follows_cf_conventions_time_first(ensured, tmp_path):
    import xarray as xr

    r = simulate(ensured(load_scenario("case2")).replace_run(duration=4.0))
    with xr.open_dataset(r.save(tmp_path)["nc"], engine="h5netcdf") as ds:
        assert ds.attrs["Conventions"].startswith("CF") and ds.attrs["angles"] == "rad"
        assert ds["time"].attrs["units"] == "s"
        for name, var in ds.data_vars.items():
            assert "units" in var.attrs and "long_name" in var.attrs, name
            if var.dims and var.sizes.get("time"):
                assert var.dims[0] == "time", (name, var.dims)
        assert ds["eta"].dims == ("time", "dof") and list(ds["dof"].values) == ["x", "y", "z", "roll", "pitch", "yaw"]
        assert ds["M_eta"].dims == ("time", "dof", "dof_2")
        assert ds["theta_hat"].dims == ("time", "parameter")
        assert ds["eta"].attrs["units"] == SIGNAL_UNITS["eta"][0]
        np.testing.assert_array_equal(ds["eta"].values, r["eta"].T)
        np.testing.assert_array_equal(ds["M_eta"].values, r["M_eta"])


def test_a_campaign_uses_the_names_and_units_of_a_run(ensured, tmp_path, cache_dir):
    import xarray as xr

    from auvrac.app.campaign import run_campaign

    ensured(load_scenario("case2"))
    path = tmp_path / "two.toml"
    path.write_text('name = "two"\ndescription = "two runs"\nbase = "case2"\nruns = 2\nseed = 1\n'
                    '[[factors]]\nkey = "uncertainty.scale.Z_wdot"\ndesign = "uniform"\nlow = 0.9\nhigh = 1.1\n')
    campaign = run_campaign(path, out=tmp_path / "c", workers=1, cache=cache_dir, keep_every=1, lyapunov=False)
    run = to_dataset(simulate(ensured(load_scenario("case2")).replace_run(duration=4.0)))
    for name in ("e", "tau"):
        assert campaign[name].attrs["units"] == run[name].attrs["units"]
        assert campaign[name].attrs["long_name"] == run[name].attrs["long_name"]
    assert campaign["time"].attrs["units"] == run["time"].attrs["units"] == "s"
    assert campaign.attrs["angles"] == run.attrs["angles"] == "rad"
    with xr.open_dataset(tmp_path / "c" / "two.nc", engine="h5netcdf") as ds:
        assert ds["e"].attrs["units"] == run["e"].attrs["units"]
        assert ds["e"].dims == ("run", *run["e"].dims) == ("run", "time", "dof")
        assert ds["tau"].dims[1:] == run["tau"].dims and list(ds["dof"].values) == list(run["dof"].values)
        np.testing.assert_array_equal(ds["time"].values, campaign["time"].values)
        old = ds.load().rename({"dof": "axis"}).transpose("run", "axis", "time", ...)  # auvrac 0.3's layout
    from auvrac.runtime.campaign_result import open_campaign, upgrade

    old.to_netcdf(tmp_path / "old.nc", engine="h5netcdf")
    again = open_campaign(tmp_path / "old.nc")
    assert again["e"].dims == ("run", "time", "dof") and again["max_error_after_settling"].dims == ("run", "dof")
    np.testing.assert_array_equal(again["e"].values, campaign["e"].values)
    assert upgrade(campaign) is campaign                                      # today's file: as it is


def test_simulate_draws_the_figure_set_and_plot_redraws_it(ensured, tmp_path, capsys):
    from matplotlib.image import imread

    ensured(load_scenario("bluerov2-saturated"))
    assert main(["simulate", "bluerov2-saturated", "--duration", "6", "--output-step", "0.1",
                 "--out", str(tmp_path)]) == 0
    r = load_result(tmp_path / "bluerov2-saturated.nc")
    assert r.t[-1] == pytest.approx(6.0) and r.t[1] - r.t[0] == pytest.approx(0.1)
    kinds = ("pose", "errors", "forces", "estimates", "lyapunov", "path3d")
    for kind in kinds:
        image = imread(tmp_path / f"bluerov2-saturated-{kind}.png")
        assert image.shape[0] > 300 and image.shape[1] > 500, kind
        assert image[..., :3].std() > 0.05, f"{kind} is blank"          # something is drawn on it
    capsys.readouterr()
    assert main(["plot", str(tmp_path / "bluerov2-saturated.nc"), "--what", "pose,forces",
                 "--out", str(tmp_path / "again"), "--animate"]) == 0
    assert sorted(p.name for p in (tmp_path / "again").iterdir()) == ["bluerov2-saturated-forces.png",
                                                                       "bluerov2-saturated-pose.png",
                                                                       "bluerov2-saturated.gif"]
    assert main(["plot", str(tmp_path / "bluerov2-saturated.nc"), "--what", "nonsense"]) == 2
    assert "no figure nonsense" in capsys.readouterr().err


def test_no_figures_and_bad_results(tmp_path, capsys, ensured):
    ensured(load_scenario("case2"))
    assert main(["simulate", "case2", "--duration", "2", "--no-figures", "--out", str(tmp_path)]) == 0
    assert not list(tmp_path.glob("*.png"))
    (tmp_path / "broken.nc").write_bytes(b"not a netCDF file")
    capsys.readouterr()
    assert main(["plot", str(tmp_path / "broken.nc")]) == 2
    assert "cannot be read as a result" in capsys.readouterr().err
    assert main(["simulate", "case2", "--duration", "3", "--output-step", "0.7", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "--duration 3 --output-step 0.7 does not fit scenario 'case2'" in err and "does not divide" in err
    assert main(["plot", str(tmp_path / "missing.nc")]) == 2
    assert "missing.nc does not exist" in capsys.readouterr().err
