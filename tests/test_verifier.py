"""The Lyapunov verifier: correct laws accepted, printed errata and mutants rejected, laws of one's own judged right.

The mutation tests are the test that the verifier can fail: every mutant is a
plausible mistake in a law (a sign, a dropped term, a wrong update law, an
adaptation removed, a wrong gain relation), and each must be rejected. The
catalogue in tests/verifier_laws/ holds laws of one's own, each with its
expected verdict and the argument for it.
"""

import dataclasses
import functools
from pathlib import Path

import pytest
import sympy as sp
from verifier_laws import CASES

from auvrac.derive.controllers import declare, norm, signals
from auvrac.derive.verifier import SIZES, VERIFY_P, verify, verify_declaration

pytestmark = pytest.mark.slow
POINTS, CLIMB = 1500, 4
EXAMPLE = Path(__file__).parents[1] / "examples" / "sigma_modification.py"


def law(name, errata=()):
    return declare(name, signals(6, VERIFY_P), errata)


def declared(name, errata=(), points=POINTS, climb=CLIMB):
    return verify_declaration(lambda sig: declare(name, sig, errata), points=points, climb=climb)


@pytest.mark.parametrize("name", ["theorem1", "theorem2", "remark5", "remark5-alpha-dz", "theorem2-aw", "remark5-aw",
                                  "theorem2-proj", "remark5-awp"])
def test_corrected_laws_are_accepted(name):
    cert = declared(name)
    assert cert.passed, cert.failed_steps()
    assert cert.margin <= 1e-9
    steps = {s.step.split(" (")[0] for s in cert.steps}
    assert {"law reads only implementable signals", "K positive definite", "Gamma positive definite",
            "estimates non-negative", "law defined everywhere", "V positive definite", "V_dot along the closed loop",
            "decomposition V_dot = bound + remainders", "remainder <= 0", "counterexample search"} <= steps
    identity = next(s for s in cert.steps if s.step.startswith("decomposition"))
    assert all(f"n={n}, p={p}" in identity.size for n, p in SIZES)  # every size checked


@pytest.mark.parametrize("erratum, words", [
    ("S_r", "eta_des_dot"),                  # the printed S_r leaves M0 (eta_des_ddot - eta_des_dot)
    ("tau_s_sign", "S0**2/rho"),             # +||S||^2 / rho
])
def test_printed_errata_fail_the_identity_with_a_counterexample(erratum, words):
    cert = declared("theorem1", (erratum,), points=4000, climb=10)
    assert not cert.passed
    identity = next(s for s in cert.steps if s.step.startswith("decomposition"))
    assert not identity.passed and words in identity.detail, identity.detail
    assert cert.counterexample is not None and cert.counterexample["V_dot - bound"] > 0


@pytest.mark.parametrize("law_name", ["theorem1", "theorem2"])
def test_printed_c_is_not_integrable(law_name):
    # c = delta exp(-sigma) is a constant: the pointwise bound holds with it, its integral (eq. 19) does not.
    cert = declared(law_name, ("c_constant",))
    assert not cert.passed
    step = next(s for s in cert.steps if s.step == "c(t) positive and integrable")
    assert not step.passed and "exp(-sigma)" in step.detail and "does not decay" in step.detail, step.detail


def test_printed_gamma_makes_V_indefinite():
    cert = declared("theorem1", ("gamma_update",))
    step = next(s for s in cert.steps if s.step == "V positive definite")
    assert not step.passed and "V = -" in step.detail, step.detail
    gamma = next(s for s in cert.steps if s.step == "Gamma positive definite")
    assert not gamma.passed and "negative definite" in gamma.detail


def _inside_projection(proj):
    from auvrac.derive.controllers import Projection
    from auvrac.derive.lemmas import ramp

    sig, pr = proj.sig, proj.projection
    u = [(sig.Theta_hat[i] - sig.theta_c[i]) / sig.theta_r[i] for i in range(sig.p)]
    chi_hi = sp.Matrix([ramp((u[i] - 0.5) / sig.proj_eps) for i in range(sig.p)])
    wrong = Projection(pr.z, chi_hi, pr.chi_lo, pr.a, pr.b)
    return dataclasses.replace(proj, projection=wrong, Theta_hat_dot=sig.Gamma * (pr.z - wrong.m()))


def _mutants():
    t1, t2 = law("theorem1"), law("theorem2")
    s1, s2 = t1.sig, t2.sig
    nS1 = norm(t1.S)
    c = s1.delta * sp.exp(-s1.sigma * s1.t)
    taw = law("theorem2-aw")
    saw = taw.sig
    c_aw = saw.delta * sp.exp(-saw.sigma * saw.t)
    return {
        "K S sign flipped": dataclasses.replace(t1, tau_eta=t1.tau_eta - 2 * s1.K * t1.S),
        "M0 S_r dropped": dataclasses.replace(t1, tau_eta=t1.tau_eta - s1.M0 * t1.S_r),
        "H0 dropped": dataclasses.replace(t1, tau_eta=t1.tau_eta - s1.H0),
        "zeta Theta_hat sign flipped": dataclasses.replace(t1, tau_eta=t1.tau_eta - 2 * s1.zeta * s1.Theta_hat),
        "alpha_hat S/2 dropped": dataclasses.replace(t1, tau_eta=t1.tau_eta - s1.alpha_hat * t1.S / 2),
        "Theta_hat_dot uses e, not S": dataclasses.replace(t1, Theta_hat_dot=s1.Gamma * s1.zeta.T * s1.e),
        "Theta_hat_dot sign flipped": dataclasses.replace(t1, Theta_hat_dot=-t1.Theta_hat_dot),
        "alpha_hat adaptation removed": dataclasses.replace(t1, alpha_hat_dot=sp.S.Zero),
        "alpha_hat_dot without the 1/2": dataclasses.replace(
            t1, alpha_hat_dot=s1.gamma_a * ((t1.S.T * t1.S)[0] + norm(t1.S_r) * nS1)),
        "tau_s with the printed sign": law("theorem1", ("tau_s_sign",)),
        "c constant": law("theorem1", ("c_constant",)),
        "S_r as printed": law("theorem1", ("S_r",)),
        "beta_hat adaptation removed": dataclasses.replace(t2, beta_hat_dot=sp.S.Zero),
        "beta term with beta_hat, not beta_hat^2": dataclasses.replace(
            t2, tau_eta=t2.tau_eta - s2.beta_hat**2 * t2.S / (norm(t2.S) * s2.beta_hat + c)
            + s2.beta_hat * t2.S / (norm(t2.S) * s2.beta_hat + c)),
        "robust beta term dropped": dataclasses.replace(
            t2, tau_eta=t2.tau_eta - s2.beta_hat**2 * t2.S / (norm(t2.S) * s2.beta_hat + c)),
        # anti-windup done wrong: the robust term switched off while saturated, or the switch inverted
        "robust term off while saturated": dataclasses.replace(
            taw, tau_eta=taw.tau_eta - saw.sat * saw.beta_hat**2 * taw.S / (norm(taw.S) * saw.beta_hat + c_aw)),
        # projection done wrong: the switch acts inside the box (from half its width on)
        "projection acting inside the box": _inside_projection(law("theorem2-proj")),
        "anti-windup switch inverted": dataclasses.replace(
            taw, beta_hat_dot=taw.beta_hat_dot / (1 - saw.sat) * saw.sat,
            dead_zone_beta=saw.sat),
    }


#: The mutants' names, for the test ids; the mutants are declared when a test first needs them (declaring
#: them costs a second of SymPy, which collecting the tests should not).
MUTANT_NAMES = ("K S sign flipped", "M0 S_r dropped", "H0 dropped", "zeta Theta_hat sign flipped",
                "alpha_hat S/2 dropped", "Theta_hat_dot uses e, not S", "Theta_hat_dot sign flipped",
                "alpha_hat adaptation removed", "alpha_hat_dot without the 1/2", "tau_s with the printed sign",
                "c constant", "S_r as printed", "beta_hat adaptation removed",
                "beta term with beta_hat, not beta_hat^2", "robust beta term dropped",
                "robust term off while saturated", "projection acting inside the box", "anti-windup switch inverted")
mutants = functools.cache(_mutants)


@pytest.mark.parametrize("name", MUTANT_NAMES)
def test_every_mutant_is_rejected(name):
    assert tuple(mutants()) == MUTANT_NAMES and len(MUTANT_NAMES) >= 12
    cert = verify(mutants()[name], points=POINTS, climb=CLIMB)
    assert not cert.passed, f"mutant {name!r} was accepted"


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_laws_of_ones_own(case):
    assert len(CASES) >= 30
    cert = verify_declaration(case.declare, points=POINTS, climb=CLIMB)
    failed = [s.step for s in cert.failed_steps()]
    assert cert.passed == case.accept, (case.why, failed, [s.detail for s in cert.failed_steps()][:2])
    if not case.accept:
        assert any(f.startswith(case.fails) for f in failed), (case.fails, failed)


def test_counterexamples_satisfy_the_assumptions():
    # A wrong law's counterexample is a point of the problem: K, Gamma, M_eta positive definite,
    # the norm bounds, t >= 0 (re-checked inside the search; here once more from outside).
    import numpy as np

    cert = declared("theorem1", ("tau_s_sign",), points=4000, climb=10)
    x = cert.counterexample
    n = 6
    K = np.array([[x[f"K_{min(i, j)}_{max(i, j)}"] for j in range(n)] for i in range(n)])
    M0 = np.array([[x[f"M0_{min(i, j)}_{max(i, j)}"] for j in range(n)] for i in range(n)])
    MD = np.array([[x[f"MD_{min(i, j)}_{max(i, j)}"] for j in range(n)] for i in range(n)])
    assert np.linalg.eigvalsh(K).min() > 0 and np.linalg.eigvalsh(M0 + MD).min() > 0
    assert np.abs(np.linalg.eigvalsh(MD)).max() <= x["alpha1"] * (1 + 1e-12) and x["alpha"] >= x["alpha1"]
    assert x["t"] >= 0 and x["rho"] > 0
    shown = cert.counterexample_summary()
    assert "rho" in shown and "V_dot - bound" in shown and len(shown) <= 17


def test_cli_verify_as_printed(capsys):
    from auvrac.app.cli import main

    assert main(["verify", "--controller", "theorem1", "--as-printed", "--points", "1500"]) == 0
    out = capsys.readouterr().out
    assert out.count("REJECTED") == 4 and out.count("ACCEPTED") == 1
    assert "every erratum must be rejected and every corrected law accepted: yes" in out


def test_user_declared_sigma_modification():
    from auvrac.core.user_code import load_user_module

    module = load_user_module(EXAMPLE)
    cert = verify_declaration(module.declare, points=POINTS, climb=CLIMB)
    assert cert.passed, cert.failed_steps()
    assert "sigma_theta" in cert.constants
    # The same law claimed with Theorem 2's bound (no price for the modification) is wrong.
    cert = verify_declaration(lambda sig: dataclasses.replace(module.declare(sig), claim_extra=None), points=POINTS,
                              climb=CLIMB)
    assert not cert.passed and "sigma_theta" in next(
        s.detail for s in cert.steps if s.step.startswith("decomposition"))


def test_verify_file_errors(tmp_path, capsys):
    from auvrac.app.cli import main

    bad = tmp_path / "nothing.py"
    bad.write_text("x = 1\n")
    assert main(["verify", "--file", str(bad)]) == 2
    assert "declare(sig)" in capsys.readouterr().err
    cases = {"syntax.py": ("def declare(sig)\n    return 1\n", "line 1"),
             "attribute.py": ("def declare(sig):\n    return sig.no_such_field\n", "line 2"),
             "nonlaw.py": ("def declare(sig):\n    return 42\n", "not a ControllerLaw")}
    for name, (text, words) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        assert main(["verify", "--file", str(path)]) == 2, name
        err = capsys.readouterr().err
        assert words in err and str(path) in err and "Traceback" not in err, err


def test_each_lemma_check_refuses_a_broken_hypothesis_by_itself():
    # The checks alone, without the random search behind them: every hypothesis a lemma
    # states is decided, and an instance that breaks one is refused with the reason.
    import sympy as sp

    from auvrac.derive.lemmas import (
        LemmaContext,
        cauchy_schwarz,
        completing_square,
        fraction_bound,
        nonpositive_factor,
        quadratic_form,
        rayleigh,
    )

    x, y = sp.symbols("x y", real=True)
    c = sp.Symbol("c", positive=True)
    v = sp.Matrix([x, y])
    X = sp.Matrix(2, 2, sp.symbols("X0:4", real=True))
    Xs = sp.Matrix([[X[0], X[1]], [X[1], X[3]]])
    bound = sp.Symbol("b_X", positive=True)
    context = LemmaContext(bounds=((X, (bound,), "||X|| <= b_X"), (Xs, (bound,), "||Xs|| <= b_X")))
    norm_v = sp.sqrt(x**2 + y**2)
    good = [nonpositive_factor(-x**2 - c, "square"), completing_square(v, c, "c > 0"),
            fraction_bound(x**2, c), quadratic_form(v, sp.eye(2), c),
            rayleigh(v, Xs, bound, norm_v, c, "bound"), cauchy_schwarz(v, X, v, bound, norm_v, norm_v, "bound")]
    for instance in good:
        ok, why = instance.check(context)
        assert ok, (instance.lemma, why)
    broken = {
        "sign of the expression": nonpositive_factor(x**2 + c, "wrong"),
        "sign of the scale (square)": completing_square(v, -c, "wrong"),
        "x >= 0": fraction_bound(x, c),
        "c > 0": fraction_bound(x**2, x),
        "P >= 0": quadratic_form(v, -sp.eye(2), c),
        "sign of the scale (quadratic)": quadratic_form(v, sp.eye(2), -c),
        "sign of the scale (Rayleigh)": rayleigh(v, Xs, bound, norm_v, -c, "wrong"),
        "the norm (Rayleigh)": rayleigh(v, Xs, bound, x, c, "wrong"),
        "X symmetric": rayleigh(v, X, bound, norm_v, c, "wrong"),
        "the norm (Cauchy-Schwarz)": cauchy_schwarz(v, X, v, bound, norm_v, x + y, "wrong"),
        "an assumed bound": cauchy_schwarz(v, X, v, c, norm_v, norm_v, "wrong"),
        "a bound on an undeclared matrix": cauchy_schwarz(v, 2 * X, v, bound, norm_v, norm_v, "wrong"),
    }
    for what, instance in broken.items():
        ok, why = instance.check(context)
        assert not ok, f"{what}: accepted ({why})"
        assert why, what


def test_a_declaration_that_assigns_into_its_signals_cannot_change_the_next_ones():
    # signals(n, p) builds its symbols once; every caller still gets matrices of its own
    from auvrac.derive.controllers import signals

    first = signals(2, 2)
    k00 = first.K[0, 0]
    first.K[0, 0] = -k00
    first.e[0] = 0
    again = signals(2, 2)
    assert again.K[0, 0] == k00 and again.e[0] != 0
