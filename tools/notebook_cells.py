"""The cells of the notebooks in notebooks/ (see make_notebooks.py): (kind, text) pairs."""

MODEL = [
    ("md", """
# 1. The model

A vehicle file becomes a symbolic 6-DOF model in Fossen's form and its earth-fixed
(eta-frame) version (paper eq. 1-3), with the regressor zeta the adaptive
controllers need. This notebook loads nps-auv2, derives it, looks at a few
entries, and runs the structural checks.
"""),
    ("code", """
import time

import sympy as sp

from auvrac import derive_model, load_vehicle
from auvrac.derive.checks import run_checks

vehicle = load_vehicle("nps-auv2")
print(vehicle.description)
print("source:", vehicle.source)
print("not checked against the original:", ", ".join(vehicle.unchecked))
"""),
    ("code", """
t = time.perf_counter()
plant = derive_model(vehicle, "plant").earth
model = derive_model(vehicle, "controller")
reg = model.regressor
print(f"derived plant, nominal model and regressor in {time.perf_counter() - t:.2f} s")
print("adapted parameters Theta_p:", [p.name for p in reg.adapted])
"""),
    ("md", """
M_eta = J^-T M J^-1 is kept structured (no expansion); its heave-heave entry,
and the number of operations in the whole matrix:
"""),
    ("code", """
print(sp.count_ops(plant.M_eta[2, 2]), "operations in M_eta[2, 2]")
print(sum(sp.count_ops(e) for e in plant.M_eta), "operations in M_eta")
plant.M_eta[2, 2]
"""),
    ("md", """
The regressor for one axis: how the yaw component of H depends on N_rdot
(one column of zeta, eq. 3):
"""),
    ("code", """
j = [p.name for p in reg.adapted].index("N_rdot")
reg.zeta[5, j]
"""),
    ("md", """
C_eta is not skew-symmetric, but s^T (M_eta_dot - 2 C_eta) s = 0 is; these
and the other structural properties are checked exactly where SymPy decides them
cheaply, and at 200 seeded random points otherwise:
"""),
    ("code", """
results, timings = run_checks(vehicle, points=200)
for r in results:
    print(f"{r.model:<11} {r.name:<40} {'pass' if r.passed else 'FAIL'}  {r.method:<18} {r.error:.1e}")
assert all(r.passed for r in results)
"""),
]

PROOFS = [
    ("md", """
# 2. The proofs

The verifier checks every obligation of the Lyapunov argument: the law reads only
what a vehicle can measure, its gains are positive definite from their declared
structure, the estimates stay non-negative, the law is defined everywhere, V_dot
equals the claimed bound plus lemma instances whose hypotheses are checked, at
n = 1, 2 and 6 degrees of freedom with p = 1, 2 and 3 adapted parameters, and no
counterexample exists inside the assumptions. The corrected Theorems 1 and 2 pass;
each printed erratum of the paper fails with its reason; a law of one's own is
verified the same way.
"""),
    ("code", """
from auvrac import verify, verify_as_printed


def show(cert):
    print(f"{cert.law} {cert.errata or ''}: {'ACCEPTED' if cert.passed else 'REJECTED'} ({cert.seconds:.1f} s)")
    for s in cert.steps:
        print(f"  {'ok  ' if s.passed else 'FAIL'} {s.step} [{s.engine}]: {s.detail[:160]}")

for name in ("theorem1", "theorem2"):
    show(verify(name, points=2000))
"""),
    ("md", """
The four errata as printed: each is rejected, with the residual of the identity
(S_r: a momentum left over; c constant: delta exp(-sigma) - delta exp(-sigma t);
tau_s's sign: ||S||^2/rho) and, where it shows numerically, a counterexample
re-checked inside the assumptions; for Gamma < 0, a point where V < 0.
"""),
    ("code", """
for cert in verify_as_printed("theorem1", points=2000)[1:]:
    failed = cert.failed_steps()
    print(f"{cert.errata[0]}: REJECTED by {', '.join(s.step for s in failed)}")
    print("   ", failed[0].detail[:240])
    if cert.counterexample:
        print("    counterexample:", cert.counterexample_summary())
"""),
    ("md", """
A modified law of one's own: Theorem 2 with sigma-modification of
Theta_hat_dot (`examples/sigma_modification.py`), with the bound it really
satisfies; with Theorem 2's bound instead, it is rejected.
"""),
    ("code", """
import dataclasses
import pathlib

from auvrac.core.user_code import load_user_module

module = load_user_module(pathlib.Path("..") / "examples" / "sigma_modification.py")
show(verify(module.declare, points=2000))
show(verify(lambda sig: dataclasses.replace(module.declare(sig), claim_extra=None), points=2000))
"""),
]

STUDY = [
    ("md", """
# 3. The paper's study

Cases I and II of section IV, reproduced: figures 1-6 and the summary table,
with the comparison against the paper's claims (measured, not asserted).
"""),
    ("code", """
import pathlib
import tempfile

from IPython.display import Image, Markdown, display

from auvrac import reproduce

out = pathlib.Path(tempfile.mkdtemp()) / "reproduction"
rep = reproduce(out, verify=False)
for k in range(1, 7):
    display(Image(filename=str(out / "figures" / f"fig{k}.png")))
"""),
    ("code", """
display(Markdown((out / "summary.md").read_text()))
"""),
]

EDIT = [
    ("md", """
# 4. Edit and regenerate

Numbers are run-time inputs; structure is code. Changing a number in a vehicle
file needs no regeneration; adding a hydrodynamic coefficient does. Then the
model is checked again, the law re-verified, the run repeated and compared.
"""),
    ("code", """
import dataclasses
import pathlib
import tempfile
import time

import matplotlib.pyplot as plt
import numpy as np

from auvrac import generate, load_scenario, load_vehicle, simulate, verify
from auvrac.core.vehicle import vehicle_path

work = pathlib.Path(tempfile.mkdtemp())
original = pathlib.Path(vehicle_path("nps-auv2")).read_text()
"""),
    ("md", """
A numeric edit: Z_wdot changes by 20 %. The committed code still fits: nothing is regenerated.
"""),
    ("code", """
numeric = work / "nps-numeric.toml"
numeric.write_text(original.replace("Z_wdot = -2.4e-1", "Z_wdot = -2.88e-1"))
for report in generate(load_vehicle(numeric), "remark5"):
    print(report.bundle, report.status)
"""),
    ("md", """
A structural edit: a new coefficient, heave drag Z_w|w|. The code is regenerated (timed).
"""),
    ("code", """
structural = work / "nps-structural.toml"
structural.write_text(original.replace("Z_vv = -6.8e-2", "Z_vv = -6.8e-2\\n\\"Z_w|w|\\" = -0.3"))
v_str = load_vehicle(structural)
t = time.perf_counter()
for report in generate(v_str, "remark5"):
    print(report.bundle, report.status, {k: round(s, 2) for k, s in report.seconds.items()})
print(f"regenerated in {time.perf_counter() - t:.1f} s")
"""),
    ("code", """
from auvrac.derive.checks import run_checks

results, _ = run_checks(v_str, points=100)
print(sum(r.passed for r in results), "of", len(results), "structural checks pass")
print("Remark 5 verified:", verify("remark5", points=2000).passed)
"""),
    ("md", """
The same Case II scenario on the original and on the edited vehicle, in one plot.
"""),
    ("code", """
base = load_scenario("case2")
runs = {"original": simulate(base),
        "with Z_w|w|": simulate(dataclasses.replace(base, vehicle=str(structural)))}
fig, ax = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
for label, r in runs.items():
    ax[0].plot(r.t, r["e"][2], label=label)
    ax[1].plot(r.t, np.rad2deg(r["e"][4]), label=label)
ax[0].set_ylabel("depth error, m"); ax[1].set_ylabel("pitch error, deg"); ax[1].set_xlabel("t, s")
ax[0].legend(); plt.show()
for label, r in runs.items():
    print(label, r.message, f"max |depth error| after 20 s: {np.abs(r['e'][2][r.t > 20]).max():.4f} m")
"""),
]

BLUEROV2 = [
    ("md", """
# 5. A second vehicle: BlueROV2 Heavy

The same controllers on a small fully actuated ROV with its own parameter
uncertainty. The controller's tau is a generalized force; the vehicle's eight
thrusters realise it through the allocation matrix B (6 x 8), here by the
minimum-norm solution u = B^+ tau.
"""),
    ("code", """
import matplotlib.pyplot as plt
import numpy as np

from auvrac import load_scenario, load_vehicle, simulate

scenario = load_scenario("bluerov2-theorem2")
vehicle = load_vehicle(scenario.vehicle)
print(scenario.description)
"""),
    ("code", """
r = simulate(scenario)
print(r.message, f"{r.stats['wall_time'] * 1e3:.0f} ms")
B = vehicle.thrusters.allocation()
u = np.linalg.pinv(B) @ r["tau"]          # thruster forces, N
fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
ax[0].plot(r.t, r["eta"][2], label="z"); ax[0].plot(r.t, r["eta_des"][2], "--", label="z_des")
ax[0].set_ylabel("depth, m"); ax[0].legend()
ax[1].plot(r.t, np.rad2deg(r["eta"][5]), label="yaw"); ax[1].plot(r.t, np.rad2deg(r["eta_des"][5]), "--")
ax[1].set_ylabel("yaw, deg")
for i, name in enumerate(vehicle.thrusters.names):
    ax[2].plot(r.t, u[i], lw=0.8, label=name)
ax[2].set_ylabel("thrust, N"); ax[2].set_xlabel("t, s"); ax[2].legend(ncol=4, fontsize=7)
plt.show()
print("peak thruster force:", np.abs(u).max().round(1), "N (a T200 gives about 30 N at full command)")
"""),
    ("code", """
err = np.abs(r["theta_hat"][:, -1] - r["theta_true"]) / np.abs(r["theta_true"])
start = np.abs(r["theta_nominal"] - r["theta_true"]) / np.abs(r["theta_true"])
for name, e0, e1 in zip(r.metadata["adapted"], start, err):
    print(f"{name:<8} relative error {e0:.3f} -> {e1:.3f}")
"""),
]

NOTEBOOKS = {"01_model": MODEL, "02_proofs": PROOFS, "03_study": STUDY, "04_edit_regenerate": EDIT,
             "05_bluerov2": BLUEROV2}
