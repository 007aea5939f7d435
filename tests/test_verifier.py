"""The Lyapunov verifier: correct laws accepted, printed errata and mutants rejected.

The mutation tests are the test that the verifier can fail: every mutant is a
plausible mistake in a law (a sign, a dropped term, a wrong update law, an
adaptation removed, a wrong gain relation), and each must be rejected.
"""

import dataclasses

import pytest
import sympy as sp

from auvrac.derive.controllers import declare, norm, signals
from auvrac.derive.verifier import VERIFY_P, verify

pytestmark = pytest.mark.slow
POINTS, CLIMB = 3000, 8


def law(name, errata=()):
    return declare(name, signals(6, VERIFY_P), errata)


@pytest.mark.parametrize("name", ["theorem1", "theorem2", "remark5", "remark5-alpha-dz"])
def test_corrected_laws_are_accepted(name):
    cert = verify(law(name), points=POINTS, climb=CLIMB)
    assert cert.passed, [s for s in cert.steps if not s.passed]
    assert cert.margin <= 1e-9
    steps = {s.step.split(" (")[0] for s in cert.steps}
    assert {"V positive definite", "V_dot along the closed loop", "decomposition V_dot = bound + remainders",
            "remainder <= 0", "counterexample search"} <= steps


@pytest.mark.parametrize("erratum, words", [
    ("S_r", "eta_des_dot"),                  # the printed S_r leaves M0 (eta_des_ddot - eta_des_dot)
    ("c_constant", "exp(-sigma)"),           # delta exp(-sigma) - delta exp(-sigma t)
    ("tau_s_sign", "S0**2/rho"),             # +||S||^2 / rho
])
def test_printed_errata_fail_the_identity_with_a_counterexample(erratum, words):
    cert = verify(law("theorem1", (erratum,)), points=POINTS, climb=CLIMB)
    assert not cert.passed
    identity = next(s for s in cert.steps if s.step.startswith("decomposition"))
    assert not identity.passed and words in identity.detail
    assert cert.counterexample is not None and cert.counterexample["V_dot - bound"] > 0


def test_printed_gamma_makes_V_indefinite():
    cert = verify(law("theorem1", ("gamma_update",)), points=POINTS, climb=CLIMB)
    first = cert.steps[0]
    assert first.step == "V positive definite" and not first.passed and "V = -" in first.detail


def _mutants():
    t1, t2 = law("theorem1"), law("theorem2")
    s1, s2 = t1.sig, t2.sig
    nS1 = norm(t1.S)
    c = s1.delta * sp.exp(-s1.sigma * s1.t)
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
    }


MUTANTS = _mutants()


@pytest.mark.parametrize("name", list(MUTANTS))
def test_every_mutant_is_rejected(name):
    assert len(MUTANTS) >= 12
    cert = verify(MUTANTS[name], points=POINTS, climb=CLIMB)
    assert not cert.passed, f"mutant {name!r} was accepted"


def test_cli_verify_as_printed(capsys):
    from auvrac.cli import main

    assert main(["verify", "--controller", "theorem1", "--as-printed", "--points", "2000"]) == 0
    out = capsys.readouterr().out
    assert out.count("REJECTED") == 4 and out.count("ACCEPTED") == 1
    assert "every erratum must be rejected and every corrected law accepted: yes" in out


def test_user_declared_sigma_modification(tmp_path):
    from auvrac.cli import _law_from_file

    path = __import__("pathlib").Path(__file__).parents[1] / "examples" / "sigma_modification.py"
    law_file = _law_from_file(str(path), signals(6, VERIFY_P))
    assert verify(law_file, points=POINTS, climb=CLIMB).passed
    # The same law claimed with Theorem 2's bound (no price for the modification) is wrong.
    wrong = dataclasses.replace(law_file, claim_extra=None)
    cert = verify(wrong, points=POINTS, climb=CLIMB)
    assert not cert.passed and "sigma_theta" in next(
        s.detail for s in cert.steps if s.step.startswith("decomposition"))


def test_verify_file_errors(tmp_path, capsys):
    from auvrac.cli import main

    bad = tmp_path / "nothing.py"
    bad.write_text("x = 1\n")
    assert main(["verify", "--file", str(bad)]) == 2
    assert "declare(sig)" in capsys.readouterr().err
