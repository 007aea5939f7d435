"""The facade (from auvrac import ...): its examples run as doctests, and a new law needs no runtime change."""

import doctest
import importlib
import subprocess
import sys

import numpy as np
import pytest

import auvrac
from auvrac.app import api


@pytest.mark.slow
def test_facade_examples_run(cache_dir):
    failures, tests = doctest.testmod(api, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert tests >= 10 and failures == 0


def test_every_facade_function_has_an_example():
    for name in ("load_vehicle", "load_scenario", "derive_model", "generate", "simulate", "verify", "reproduce"):
        assert ">>>" in getattr(auvrac, name).__doc__, name


def test_import_auvrac_is_light():
    # The facade is imported on first use: neither SymPy nor CasADi at `import auvrac`.
    code = "import sys, auvrac; print('sympy' in sys.modules, 'casadi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_a_run_of_code_up_to_date_imports_no_sympy(ensured, cache_dir, tmp_path):
    # `auvrac simulate` checks that the code is up to date before every run; that check must not
    # import the derivation (SymPy alone is 0.45 s of every command's start), and a run without a
    # held allocation does not import scipy.optimize (0.37 s) either.
    from auvrac.runtime.scenario import load_scenario

    ensured(load_scenario("case2"))
    code = ("import sys\nfrom auvrac.app.cli import main\n"
            f"assert main(['simulate', 'case2', '--out', {str(tmp_path)!r}, '--cache', {str(cache_dir)!r}]) == 0\n"
            "heavy = ('sympy', 'scipy.optimize')\n"
            "print(sorted(k for k in sys.modules if k in heavy or k.startswith('auvrac.derive.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "['auvrac.derive.version']"
    assert (tmp_path / "case2.npz").is_file()


def test_runtime_never_imports_derive_and_back():
    # The house's floors: derive -> generated -> runtime; the glue (cli, pipeline, reproduce,
    # verification, api) is the one place that calls both.
    code = ("import sys, importlib, pkgutil, auvrac.runtime as r\n"
            "for m in pkgutil.iter_modules(r.__path__): importlib.import_module('auvrac.runtime.' + m.name)\n"
            "print(any(k.startswith('auvrac.derive') for k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
    code = ("import sys, importlib, pkgutil, auvrac.derive as d\n"
            "for m in pkgutil.iter_modules(d.__path__): importlib.import_module('auvrac.derive.' + m.name)\n"
            "print(any(k.startswith('auvrac.runtime') for k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


@pytest.mark.slow
def test_a_toy_law_needs_one_declaration_and_one_registry_entry(tmp_path, cache_dir):
    # A law that exists only here: Theorem 2 with twice the gain on S. One declaration, one
    # registry entry; generated, simulated and verified with nothing in the runtime changed.
    import dataclasses

    from auvrac.core.laws import LAWS, LawInfo, register

    module = tmp_path / "toy_law.py"
    module.write_text(
        "import dataclasses\n"
        "from auvrac.derive.controllers import theorem2\n\n"
        "def toy(sig, errata=()):\n"
        "    law = theorem2(sig, errata)\n"
        "    return dataclasses.replace(law, name='toy', tau_eta=law.tau_eta + sig.K * law.S)\n")
    sys.path.insert(0, str(tmp_path))
    try:
        register(LawInfo("toy", "Theorem 2 with twice the gain", "toy_law:toy",
                         gains=("gamma_alpha", "gamma_beta", "delta", "sigma")))
        scenario = auvrac.load_scenario("case2")
        scenario = dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, law="toy"))
        result = auvrac.simulate(scenario, duration=20.0)
        assert result.success and result.metadata["law"]["name"] == "toy"
        reference = auvrac.simulate("case2", duration=20.0)
        # Twice the gain: the error after 10 s is smaller than Remark 5's.
        assert np.abs(result["e"][:, -1]).max() < np.abs(reference["e"][:, -1]).max()
        cert = auvrac.verify(lambda sig: importlib.import_module("toy_law").toy(sig), points=800)
        assert cert.passed, cert.failed_steps()
    finally:
        LAWS.pop("toy", None)
        sys.path.remove(str(tmp_path))
