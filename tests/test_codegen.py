"""Generated C against SymPy, committed sources fresh, instruction budgets, no nan."""

import json

import numpy as np
import pytest

from auvrac.app.pipeline import shipped_closed_loops
from auvrac.core.vehicle import load_vehicle
from auvrac.derive.generate import generate
from auvrac.runtime.cache import package_generated_dir

from conftest import VEHICLES, model_spec

POINTS = 200


def random_input(port, rng, nominal):
    rows, cols = port.shape
    n = rows * cols
    if port.name == "eta":
        return np.concatenate([rng.normal(0, 5, 3), rng.uniform(-1.3, 1.3, 3)])
    if port.name == "nu":
        return np.concatenate([rng.normal(0, 1.5, 3), rng.normal(0, 0.4, 3)])
    if port.name == "x":
        return np.concatenate([random_input(type(port)("eta", port.expr[:6, :], "", ""), rng, nominal),
                               random_input(type(port)("nu", port.expr[6:, :], "", ""), rng, nominal)])
    if port.name in ("p", "p_model"):
        base = nominal[port.name] * rng.uniform(0.8, 1.2, len(nominal[port.name]))
        return np.concatenate([base, rng.normal(0, 1e-3, n - base.size)])
    return rng.normal(0, 100, n)


@pytest.mark.parametrize("name", VEHICLES)
def test_compiled_equals_sympy_at_random_states(name, loaded_model):
    spec_bundle = model_spec(name)
    loaded = loaded_model(name)
    assert loaded.compiled
    vehicle = load_vehicle(name)
    nominal = {k: loaded.parameter_vector(k, vehicle.nominal_values())
               for k in ("p", "p_model")}
    rng = np.random.default_rng(42)
    for spec in spec_bundle.functions:
        reference = spec.lambdify()
        compiled = loaded[spec.name]
        inputs = [[random_input(port, rng, nominal) for port in spec.inputs] for _ in range(POINTS)]
        batch = compiled.map(POINTS)
        stacked = [np.column_stack([pt[i] for pt in inputs]) if spec.inputs[i].shape[0] else
                   np.zeros((0, POINTS)) for i in range(len(spec.inputs))]
        out = batch(*stacked)
        out = out if isinstance(out, tuple) else (out,)
        for k, pt in enumerate(inputs):
            expected = reference(*pt)
            for j, port in enumerate(spec.outputs):
                if not port.shape[0]:
                    continue
                rows, cols = port.shape
                got = np.array(out[j])[:, k * cols:(k + 1) * cols].reshape(rows, cols)
                assert np.all(np.isfinite(got)), f"{spec.name}.{port.name}: non-finite at {pt}"
                want = expected[j]
                err = np.abs(got - want).max() / (np.abs(want).max() + 1e-300)
                assert err <= 1e-10, f"{spec.name}.{port.name}: relative error {err:.2e} at {pt}"


@pytest.mark.parametrize("name", VEHICLES)
def test_no_nan_at_regular_points(name, loaded_model):
    # Rest, hover and straight-line cruise: the norms, |.| and sign in the code are all at 0 here.
    loaded = loaded_model(name)
    vehicle = load_vehicle(name)
    values = vehicle.nominal_values()
    for entry in loaded.manifest["functions"]:
        f = loaded[entry["name"]]
        for eta, nu in [(np.zeros(6), np.zeros(6)), (np.zeros(6), np.r_[1.5, 0, 0, 0, 0, 0])]:
            args = []
            for port in entry["inputs"]:
                n = port["shape"][0]
                if port["name"] in ("p", "p_model"):
                    p = loaded.parameter_vector(port["name"], values)
                    args.append(np.concatenate([p, np.eye(6).ravel()])[:n])
                else:
                    args.append({"eta": eta, "nu": nu, "x": np.r_[eta, nu]}.get(port["name"], np.zeros(n)))
            for out in (f(*args) if f.n_out() > 1 else [f(*args)]):
                assert np.all(np.isfinite(np.array(out))), entry["name"]
        jac_names = [d for d in entry["derivatives"] if d.startswith("jac_")]
        assert not entry["dae"] or jac_names, f"{entry['name']}: CVODES needs jac_ in the library"


@pytest.mark.parametrize("name", VEHICLES)
def test_committed_sources_are_fresh(name):
    # generated/ is never edited by hand: regenerate and compare with what is committed.
    code = generate(model_spec(name))
    folder = package_generated_dir() / code.name
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["hash"] == code.hash, (
        f"generated/{code.name} is stale: run `auvrac generate --all --out generated --force` "
        "and commit (and bump GENERATOR_VERSION if the generator changed)")
    assert (folder / manifest["c_source"]).read_text() == code.c_source


@pytest.mark.slow
@pytest.mark.parametrize("vehicle_name, law, actuated, sea", shipped_closed_loops())
def test_committed_closed_loops_are_fresh(vehicle_name, law, actuated, sea):
    from auvrac.derive.closed_loop import closed_loop_bundle

    code = generate(closed_loop_bundle(load_vehicle(vehicle_name), law, actuated, sea))
    manifest = json.loads((package_generated_dir() / code.name / "manifest.json").read_text())
    assert manifest["hash"] == code.hash, (
        f"generated/{code.name} is stale: run `auvrac generate {vehicle_name} --controller {law} "
        + ("--actuated " if actuated else "") + ("--sea " if sea else "") + "--out generated --force` and commit")


def test_instruction_budgets():
    # Catch expression blow-ups (a blind expansion or simplify) by instruction counts.
    budget = {"forward_dynamics": 3000, "plant_dae": 2500, "M_eta": 1500, "C_eta": 4000,
              "D_eta": 2500, "H": 3000, "H0": 1500, "zeta": 2500}
    manifest = generate(model_spec("nps-auv2")).manifest
    for entry in manifest["functions"]:
        quantity = entry["name"].removeprefix("nps_auv2_")
        if quantity in budget:
            assert entry["n_instructions"] <= budget[quantity], entry


def test_manifest_documents_ports_and_parameters():
    manifest = generate(model_spec("remus100")).manifest
    from auvrac.core.layout import Layout

    names = Layout.from_json(manifest["layouts"]["p"]).element_names()
    assert names[:3] == ["m", "W", "B"] and "X_udot" in names and "Cd_y" in names
    fd = next(f for f in manifest["functions"] if f["name"] == "remus100_forward_dynamics")
    assert [p["name"] for p in fd["inputs"]] == ["eta", "nu", "tau", "p"]
    assert fd["inputs"][0]["unit"] == "m, m, m, rad, rad, rad"
    dae = next(f for f in manifest["functions"] if f["name"] == "remus100_plant_dae")
    assert [p["name"] for p in dae["inputs"]] == ["t", "x", "z", "p", "u"] or dae["dae"]


def test_parameter_names_must_be_unique():
    import dataclasses

    bundle = model_spec("remus100")
    table = bundle.parameter_vectors["p"]
    broken = dataclasses.replace(bundle, parameter_vectors={"p": table + [table[0]]})
    with pytest.raises(ValueError, match="twice"):
        generate(broken)


def test_the_code_hash_changes_with_every_input_that_defines_it(monkeypatch):
    # The hash names the files and keys the compiled library: whatever changes the library
    # or what the runtime assumes about it must change the hash, and nothing else may.
    import dataclasses

    import auvrac.derive.generate as gen

    spec = model_spec("remus100")
    one = spec.functions[:1]
    base = dataclasses.replace(spec, functions=one)
    reference = gen.generate(base).hash
    assert gen.generate(base).hash == reference                      # deterministic
    changed = {
        "structure": dataclasses.replace(base, structure={**base.structure, "extra": 1}),
        "metadata": dataclasses.replace(base, metadata={**base.metadata, "extra": 1}),
        "functions": dataclasses.replace(base, functions=spec.functions[:2]),
    }
    for what, bundle in changed.items():
        assert gen.generate(bundle).hash != reference, what
    for attribute, value in (("COMPILER_FLAGS", ("-O2", "-fPIC", "-shared")), ("GENERATOR_VERSION", "test")):
        with monkeypatch.context() as m:
            m.setattr(gen, attribute, value)
            assert gen.generate(base).hash != reference, attribute
    with monkeypatch.context() as m:
        m.setattr(gen.ca, "__version__", "0.0.0")
        assert gen.generate(base).hash != reference, "casadi version"


def test_the_jacobian_is_split_over_units_of_its_own(tmp_path):
    # generate.UNITS: jacF's column blocks apart from the right-hand side (the first block's unit also
    # holds the jacF that calls them), and what is evaluated at output times in a unit of its own:
    # translation units of one C file selected by a macro and compiled at once; without a macro the
    # file refuses to compile
    import subprocess

    from auvrac.derive.generate import UNITS
    from auvrac.runtime.build import find_compiler

    folder = package_generated_dir() / "nps_auv2_theorem1"
    manifest = json.loads((folder / "manifest.json").read_text())
    units = {u["role"]: u for u in manifest["units"]}
    assert sorted(units) == ["functions", "jacobian", "jacobian1", "outputs"]
    for role, unit in units.items():
        assert (unit["define"], tuple(unit["flags"])) == UNITS[role]
    assert units["jacobian"]["functions"] == ["jacF_block0", "jacF"]
    assert units["jacobian1"]["functions"] == ["jacF_block1"]
    assert sorted(units["outputs"]["functions"]) == sorted(f"nps_auv2_theorem1_{k}" for k in
                                                           ("outputs", "diagnostics", "lyapunov"))
    assert "nps_auv2_theorem1_dae" in units["functions"]["functions"]
    exported = [e["name"] for e in manifest["functions"]] + ["jacF", "jacF_block0", "jacF_block1"]
    assert sorted(n for u in units.values() for n in u["functions"]) == sorted(exported)
    source = folder / manifest["c_source"]
    proc = subprocess.run([find_compiler(), "-E", str(source)], capture_output=True, text=True)
    assert proc.returncode != 0 and "compile this file once per unit" in proc.stderr
    for unit in units.values():
        text = subprocess.run([find_compiler(), "-E", f"-D{unit['define']}", str(source)], capture_output=True,
                              text=True, check=True).stdout
        for name in exported:
            assert (f" int {name}(const " in text) == (name in unit["functions"]), (unit, name)


def test_the_column_blocks_make_the_whole_jacobian():
    # derive/jacobian_blocks.py: the blocks side by side are d ode/dx, and the wrapper's offsets are
    # where each block's nonzeros start in the whole matrix's compressed columns
    import casadi as ca

    from auvrac.derive.jacobian_blocks import jacobian_blocks, wrapper_source

    x, p = ca.SX.sym("x", 5), ca.SX.sym("p", 2)
    t, z, u = ca.SX.sym("t"), ca.SX(0, 1), ca.SX.sym("u", 1)
    ode = ca.vertcat(x[1] * x[2], ca.sin(x[0]) + p[0] * x[4], x[3] ** 2 * u, t * x[0], p[1] * x[2] * x[4])
    blocks = jacobian_blocks(ode, [t, x, z, p, u], 2)
    whole = ca.jacobian(ode, x)
    args = [0.3, [0.1, -0.4, 0.7, 1.1, -0.2], ca.DM(0, 1), [2.0, -3.0], [0.5]]
    assert float(ca.norm_inf(ca.horzcat(*[b(*args) for b in blocks]) - ca.Function("J", [t, x, z, p, u],
                                                                                    [whole])(*args))) == 0
    source = wrapper_source(blocks)
    assert f"r[0] = res[0] + {blocks[0].nnz_out(0)};" in source and "r[0] = res[0] + 0;" in source
    assert blocks[0].nnz_out(0) + blocks[1].nnz_out(0) == whole.nnz()


def test_an_exported_law_is_one_unit_and_a_model_two():
    # an exported law's C file is compiled as it is, by the vehicle's tools: one unit, no guards; a
    # vehicle model's functions are shared between two units, each function in one of them
    from auvrac.derive.exported_law import law_bundle

    code = generate(law_bundle(load_vehicle("nps-auv2"), "remark5"))
    (unit,) = code.manifest["units"]
    assert unit["define"] is None and "#if defined(AUVRAC_UNIT" not in code.c_source
    entries = code.manifest["functions"]
    assert unit["functions"] == [n for e in entries for n in [e["name"], *e["derivatives"]]]
    spec = model_spec("remus100")
    assert not any(f.integrator_jacobian for f in spec.functions)
    code = generate(spec)
    assert [u["role"] for u in code.manifest["units"]] == ["functions", "functions1"]
    names = [n for e in code.manifest["functions"] for n in [e["name"], *e["derivatives"]]]
    assert sorted(n for u in code.manifest["units"] for n in u["functions"]) == sorted(names)
    assert all(u["functions"] for u in code.manifest["units"])


