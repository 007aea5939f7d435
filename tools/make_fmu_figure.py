"""The figure of docs/fmu.md: the law FMU and the plant FMU coupled (tests/fmu_tools.cosimulate,
fmpy's FMI 2.0 classes) against auvrac's own software-in-the-loop run of the same scenario.

    .venv/bin/python tools/make_fmu_figure.py [--out docs/figures/fmu-cosim.png]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from fmu_tools import LawFMU, PlantFMU, cosimulate  # noqa: E402

SCENARIO = ROOT / "examples" / "remus100-fmu.toml"


def main() -> None:
    import matplotlib.pyplot as plt

    from auvrac.app.export import export_law
    from auvrac.app.fmu import export_law_fmu, export_plant_fmu
    from auvrac.app.pipeline import ensure_for
    from auvrac.runtime.controller import Controller
    from auvrac.runtime.plots import save_figure
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.sil import sil_vehicle, simulate_sil

    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default=str(ROOT / "docs" / "figures" / "fmu-cosim.png"))
    args = parser.parse_args()
    sc = load_scenario(SCENARIO)
    with tempfile.TemporaryDirectory() as tmp:
        export_law("remus100", "theorem2-floor", Path(tmp) / "package", rate=50, scenario=SCENARIO)
        ensure_for(sil_vehicle(sc), "theorem2-floor", actuated=True)
        sil = simulate_sil(sc, Controller(Path(tmp) / "package"), 50.0)
        law = LawFMU(export_law_fmu("remus100", "theorem2-floor", Path(tmp) / "law.fmu", rate=50, scenario=SCENARIO))
        plant = PlantFMU(export_plant_fmu("remus100", Path(tmp) / "plant.fmu"))
        X = cosimulate(law, plant, sil)
    Y = sil.y[:12]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    for i, name in enumerate(("x", "y", "z")):
        ax[0].plot(sil.t, Y[i], lw=2.5, alpha=0.4, label=f"{name}, SIL (auvrac)")
        ax[0].plot(sil.t, X[i], "k--", lw=0.9, label=f"{name}, FMUs (fmpy)" if i == 0 else None)
    ax[0].plot(sil.t, np.rad2deg(Y[5]) / 20, lw=2.5, alpha=0.4, label="yaw / 20 deg, SIL")
    ax[0].plot(sil.t, np.rad2deg(X[5]) / 20, "k--", lw=0.9)
    ax[0].set_xlabel("t, s")
    ax[0].set_ylabel("m (yaw in units of 20 deg)")
    ax[0].legend(fontsize=7)
    ax[0].set_title("law FMU + plant FMU against software in the loop", fontsize=9)
    ax[1].semilogy(sil.t[1:], np.abs(X - Y).max(axis=0)[1:] + 1e-16, lw=1)
    ax[1].set_xlabel("t, s")
    ax[1].set_ylabel("max_i |x_i FMU - x_i SIL| (m, rad, m/s, rad/s)")
    ax[1].set_title(f"difference: at most {np.abs(X - Y).max():.2g} (states up to {np.abs(Y).max():.2g})",
                    fontsize=9)
    fig.suptitle("REMUS 100, Theorem 2 with a floor on c(t), 50 Hz (examples/remus100-fmu.toml)", fontsize=10)
    print(f"largest difference {np.abs(X - Y).max():.3g}, relative {np.abs(X - Y).max() / np.abs(Y).max():.3g}")
    print(save_figure(fig, Path(args.out)))


if __name__ == "__main__":
    main()
