"""Faults and bad input, injected for real through the command line.

Every test runs ``python -m auvrac`` in a subprocess and checks the exit
status, the message and what is on disk afterwards. Nothing that fails is
mocked: the library is truncated on disk, the signal is sent to the process,
the compiler is taken off PATH. Exit statuses: 0 ok, 1 a check or run
failed, 2 bad input, 130 interrupted.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from fault_tools import cli, digest, edited, scenario  # noqa: F401

from auvrac.core.vehicle import vehicle_path
from auvrac.runtime.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.xdist_group("compiled-loops")


def libraries(cache: Path) -> list[Path]:
    return sorted((cache / "lib").glob("*.so")) if (cache / "lib").is_dir() else []


@pytest.fixture(scope="module")
def warm(cache_dir, ensured_module):
    """The session cache with nps-auv2 under Theorem 1 and Remark 5, and remus100's model, compiled."""
    from auvrac.app.pipeline import ensure_model
    from auvrac.core.vehicle import load_vehicle

    for name in ("case1-rho1", "case2"):
        ensured_module(load_scenario(name))
    ensure_model(load_vehicle("remus100"), cache=cache_dir)
    return cache_dir


@pytest.fixture
def private_cache(warm, tmp_path) -> Path:
    """A copy of the warm cache's libraries, free to damage."""
    cache = tmp_path / "cache"
    shutil.copytree(warm / "lib", cache / "lib")
    return cache


# -- 1. damaged libraries ------------------------------------------------------------------------

DAMAGE = {
    "truncated": lambda p: p.write_bytes(p.read_bytes()[:1000]),
    "garbage-inside": lambda p: p.write_bytes((lambda b: b[:4000] + bytes(4000) + b[8000:])(p.read_bytes())),
    "empty": lambda p: p.write_bytes(b""),
    "record-removed-and-garbage": lambda p: (p.with_name(p.name + ".json").unlink(),
                                             p.write_bytes(b"\x7fELF" + os.urandom(5000))),
}


@pytest.mark.parametrize("damage", DAMAGE)
def test_a_damaged_library_is_rebuilt_with_a_warning(private_cache, damage):
    [library] = [p for p in libraries(private_cache) if p.name.startswith("libremus100_model")]
    good = library.read_bytes()
    DAMAGE[damage](library)
    proc = cli("generate", "remus100", cache=private_cache)
    assert proc.returncode == 0, proc.stderr
    assert "warning" in proc.stderr and "not usable" in proc.stderr and "rebuilding" in proc.stderr
    assert library.stat().st_size > 100_000 and library.read_bytes() != b""
    again = cli("generate", "remus100", cache=private_cache)
    assert again.returncode == 0 and "up to date" in again.stdout and "warning" not in again.stderr
    assert len(good) > 100_000


def test_a_damaged_closed_loop_is_rebuilt_before_a_run(private_cache, tmp_path):
    from auvrac.runtime.cache import package_generated_dir

    shipped = json.loads((package_generated_dir() / "nps_auv2_remark5" / "manifest.json").read_text())["library"]
    [library] = [p for p in libraries(private_cache) if p.name == shipped]   # (the cache may hold older ones)
    DAMAGE["truncated"](library)
    proc = cli("simulate", "--no-figures", scenario(tmp_path, duration="5.0"), "--out", tmp_path / "out",
               cache=private_cache)
    assert proc.returncode == 0, proc.stderr
    assert "not usable" in proc.stderr and "reached the end time" in proc.stdout
    assert (tmp_path / "out" / "case2.npz").exists()


def test_force_always_rebuilds(private_cache):
    [library] = [p for p in libraries(private_cache) if p.name.startswith("libremus100_model")]
    before = library.stat().st_mtime_ns
    proc = cli("generate", "remus100", "--force", cache=private_cache)
    assert proc.returncode == 0, proc.stderr
    assert "up to date" not in proc.stdout and library.stat().st_mtime_ns != before


# -- 2. Ctrl-C ---------------------------------------------------------------------------------


def test_ctrl_c_stops_the_run_keeps_what_was_computed_and_exits_130(warm, tmp_path):
    # Case I with white noise takes ~1 s of wall time per 100 s here: 4000 s take a minute.
    path = scenario(tmp_path, "case1-rho1", name='"long"', duration="4000.0", output_step="0.1")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "auvrac", "simulate", "--no-figures", str(path), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "AUVRAC_CACHE": str(warm)})
    line = ""
    while "simulating long" not in line:              # the run has started (the code is loaded)
        line = proc.stderr.readline()
        assert line or proc.poll() is None, proc.communicate()
    time.sleep(3.0)                                   # well inside the integration
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    stdout, stderr = proc.communicate(timeout=60)
    stopped_after = time.monotonic() - sent
    assert proc.returncode == 130, stderr
    match = re.search(r"Interrupted \(Ctrl-C\) at t = ([0-9.e+]+) s", stdout)
    assert match, stdout
    t_stop = float(match.group(1))
    assert 0 < t_stop < 4000
    data = np.load(out / "long.npz")
    meta = json.loads((out / "long.json").read_text())
    assert meta["status"] == -2 and "Interrupted" in meta["message"]
    assert data["t"][-1] == pytest.approx(t_stop) and data["t"][-1] < 4000
    assert np.all(np.isfinite(data["eta"])) and data["eta"].shape[1] == data["t"].size
    csv_rows = (out / "long.csv").read_text().count("\n") - 1       # a header row
    assert csv_rows == data["t"].size
    assert stopped_after < 30, f"took {stopped_after:.1f} s to stop"   # a hang guard, not a benchmark


# -- 3. divergence -------------------------------------------------------------------------------


@pytest.mark.parametrize("base, lines, statuses", [
    ("case2", {"name": '"pitch-bias"', "bias": "[0.0, 0.0, 1000.0, 0.0, 1e9, 1000.0]"}, {1, 4}),
    ("case2", {"name": '"roll-bias"', "bias": "[0.0, 0.0, 1000.0, 3e5, 0.0, 1000.0]"}, {3}),
    ("case1-rho1", {"name": '"tiny-rho"', "rho": "1e-300", "duration": "5.0"}, {4}),
], ids=["pitch-bias-1e9", "roll-bias", "rho-1e-300"])
def test_a_diverging_run_stops_at_the_first_output_past_a_limit(warm, tmp_path, base, lines, statuses):
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.closed_loop import guard_limits
    from auvrac.runtime.result import STATUS

    path = scenario(tmp_path, base, **lines)
    out = tmp_path / "out"
    proc = cli("simulate", "--no-figures", path, "--out", out)
    assert proc.returncode == 1, proc.stderr
    name = lines["name"].strip('"')
    meta = json.loads((out / f"{name}.json").read_text())
    data = np.load(out / f"{name}.npz")
    assert meta["status"] in statuses, meta["message"]
    assert STATUS[meta["status"]] != "success"
    t_stop = float(re.search(r"Stopped at t = ([0-9.e+]+) s", proc.stdout).group(1))
    assert data["t"][-1] == pytest.approx(t_stop)
    # Every kept output but the last is inside all limits; the last is past one.
    g = guard_limits(load_scenario(path), load_vehicle(meta["vehicle"]["name"]))
    eta, nu, e, tau = data["eta"], data["nu"], data["e"], data["tau"]
    with np.errstate(over="ignore", invalid="ignore"):     # norms of 1e300 overflow to inf: past the limit
        inside = (np.all(np.isfinite(eta), axis=0) & np.all(np.isfinite(tau), axis=0)
                  & (np.abs(eta[4]) <= g["pitch"]) & np.all(np.abs(e[3:]) <= g["attitude_error"], axis=0)
                  & (np.linalg.norm(tau[:3], axis=0) <= g["force"])
                  & (np.linalg.norm(tau[3:], axis=0) <= g["moment"])
                  & (np.linalg.norm(nu[:3], axis=0) <= g["speed"]) & (np.linalg.norm(nu[3:], axis=0) <= g["rate"]))
    assert inside[:-1].all() and not inside[-1]
    # The state froze where the run left its domain: CVODES did not integrate past it.
    assert meta["stats"]["nsteps"] < 20_000, meta["stats"]


# -- 4. output paths before any work ------------------------------------------------------------


def test_output_paths_are_checked_before_any_work(tmp_path):
    cache = tmp_path / "empty-cache"
    file = tmp_path / "a-file"
    file.write_text("keep me")
    cases = [
        ("simulate", "case2", "--out", file),
        ("simulate", "case2", "--out", "/proc/auvrac-results"),
        ("reproduce", "--out", file),
        ("verify", "--json", tmp_path),
        ("verify", "--json", "/proc/auvrac/certificates.json"),
        ("generate", "remus100", "--out", file),
    ]
    for args in cases:
        proc = cli(*args, cache=cache)
        assert proc.returncode == 2, (args, proc.stderr)
        assert "error" in proc.stderr and "Traceback" not in proc.stderr
        assert proc.stdout == "", (args, proc.stdout)          # no certificate, no run
        assert libraries(cache) == [], args                     # nothing was compiled
    assert file.read_text() == "keep me"
    assert not Path("/proc/auvrac-results").exists()


# -- 5. a read-only install ----------------------------------------------------------------------


@pytest.mark.slow
def test_a_read_only_install_writes_nothing_inside_the_package(tmp_path):
    target = tmp_path / "site"
    # Built from a copy of the sources: building writes build/ and *.egg-info next to them.
    source = tmp_path / "source"
    tracked = subprocess.run(["git", "ls-files"], capture_output=True, text=True, cwd=ROOT, check=True).stdout
    for name in tracked.splitlines():
        if (ROOT / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, source / name)
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                          "--target", str(target), str(source)], capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stderr
    env = {**os.environ, "PYTHONPATH": str(target), "PYTHONDONTWRITEBYTECODE": "1"}
    where = subprocess.run([sys.executable, "-c", "import auvrac; print(auvrac.__file__)"], capture_output=True,
                           text=True, env=env, cwd=tmp_path)
    assert where.stdout.startswith(str(target)), where
    snapshot = lambda: {p: (p.stat().st_size, p.stat().st_mtime_ns) for p in target.rglob("*")}  # noqa: E731
    before = snapshot()
    for p in target.rglob("*"):
        p.chmod(p.stat().st_mode & ~0o222)
    try:
        cache = tmp_path / "cache"
        for args in (("generate", "remus100"), ("simulate", "case2", "--out", tmp_path / "out"),
                     ("verify", "--controller", "theorem1")):
            proc = cli(*args, cache=cache, env=env, cwd=tmp_path)
            assert proc.returncode == 0, (args, proc.stderr)
    finally:
        for p in target.rglob("*"):
            p.chmod(p.stat().st_mode | 0o200)
    assert snapshot() == before
    assert (tmp_path / "cache" / "locks").is_dir() and not list(target.rglob("*.lock"))


# -- 6. no compiler ------------------------------------------------------------------------------


def test_without_a_compiler_the_runs_use_the_virtual_machine(tmp_path):
    empty_bin = tmp_path / "bin"
    empty_bin.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "CC"} | {"PATH": str(empty_bin)}
    cache = tmp_path / "cache"
    proc = cli("simulate", "--no-figures", scenario(tmp_path, duration="5.0"), "--out", tmp_path / "out",
               cache=cache, env=env)
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1, proc.stderr
    assert "no C compiler" in warnings[0] and "slower" in warnings[0] and "install" in warnings[0]
    assert (tmp_path / "out" / "case2.npz").exists() and libraries(cache) == []
    gen = cli("generate", "remus100", cache=cache, env=env)
    assert gen.returncode == 0 and "no compiler" in gen.stdout and gen.stderr.count("warning") == 1


# -- 7. never overwrite silently -----------------------------------------------------------------


def test_two_scenarios_of_the_same_name_do_not_overwrite_each_other(warm, tmp_path):
    # Two files, one `name` (the stem of the result files).
    first = scenario(tmp_path, file_name="first", duration="5.0")
    second = scenario(tmp_path, file_name="second", duration="10.0")
    out = tmp_path / "out"
    assert cli("simulate", "--no-figures", first, "--out", out).returncode == 0
    kept = {p.name: digest(p) for p in out.iterdir()}
    proc = cli("simulate", "--no-figures", second, "--out", out)
    assert proc.returncode == 2 and "exist already" in proc.stderr and "--overwrite" in proc.stderr
    assert "simulating" not in proc.stderr                              # refused before the run
    assert {p.name: digest(p) for p in out.iterdir()} == kept
    assert cli("simulate", "--no-figures", second, "--out", out, "--overwrite").returncode == 0
    assert np.load(out / "case2.npz")["t"][-1] == pytest.approx(10.0)


# -- 8. bad cache entries ------------------------------------------------------------------------


def test_bad_manifests_in_the_cache_are_skipped(private_cache, tmp_path):
    for folder, text in (("junk", "{not json"), ("nps_auv2_remark5", '{"bundle": "nps_auv2_remark5"}'),
                         ("nps_auv2_model", "[1, 2]")):
        (private_cache / "sources" / folder).mkdir(parents=True)
        (private_cache / "sources" / folder / "manifest.json").write_text(text)
    proc = cli("simulate", "--no-figures", scenario(tmp_path, duration="5.0"), "--out", tmp_path / "out",
               cache=private_cache)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr


def test_the_suggested_command_repairs_an_edited_source(tmp_path):
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.loader import load_model

    path = tmp_path / "remus-edit.toml"
    text = Path(vehicle_path("remus100")).read_text().replace('name = "remus100"', 'name = "remus-edit"')
    path.write_text(text.replace('"K_p|p|" = -0.05', '"K_p|p|" = -0.05\nM_q = -1.0'))
    cache = tmp_path / "cache"
    assert cli("generate", path, cache=cache).returncode == 0
    [source] = (cache / "sources" / "remus_edit_model").glob("*.c")
    source.write_text(source.read_text() + "\n/* a hand edit */\n")
    with pytest.raises(Exception, match="never edited by hand") as info:
        load_model(load_vehicle(path), cache=cache)
    suggested = re.search(r"`auvrac (generate [^`]+)`", str(info.value)).group(1).split()
    proc = cli(*suggested, cache=cache, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert load_model(load_vehicle(path), cache=cache).compiled


# -- 9. bad input: exit 2, the file and the line, no traceback -----------------------------------


def user_files(tmp_path) -> dict[str, Path]:
    files = {"syntax": "def declare(sig)\n    return sig\n",
             "attribute": "def declare(sig):\n    gain = sig.no_such_gain\n    return gain\n",
             "non-law": "def declare(sig):\n    return 42\n"}
    out = {}
    for name, text in files.items():
        out[name] = tmp_path / f"{name}.py"
        out[name].write_text(text)
    return out


@pytest.mark.parametrize("case", ["syntax", "attribute", "non-law"])
def test_user_code_errors_name_the_file_and_line(tmp_path, case):
    path = user_files(tmp_path)[case]
    proc = cli("verify", "--file", path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert path.name in proc.stderr
    expect = {"syntax": "line 1", "attribute": "line 2", "non-law": "not a ControllerLaw"}[case]
    assert expect in proc.stderr, proc.stderr


def test_bad_inputs_exit_2_with_a_message(tmp_path):
    lib_is_file = tmp_path / "cache-lib-file"
    lib_is_file.mkdir()
    (lib_is_file / "lib").write_text("")
    no_name = edited(Path(vehicle_path("remus100")), tmp_path / "no-name.toml", name='""')
    cases = [
        (("reproduce", "--duration", "-5"), "must be a finite number > 0"),
        (("reproduce", "--duration", "0"), "must be a finite number > 0"),
        (("reproduce", "--duration", "nan"), "must be a finite number > 0"),
        (("reproduce", "--duration", "0.01", "--out", tmp_path / "rep"), "at least 0.05 s"),
        (("reproduce", "--only", "paper,figures", "--out", tmp_path / "rep"), "unknown part of the study: figures"),
        (("reproduce", "--only", ",", "--out", tmp_path / "rep"), "no part of the study was named"),
        (("check", no_name), "name"),
        (("simulate", "case2", "--cache", lib_is_file, "--out", tmp_path / "o"), "is a file, not a folder"),
        (("simulate", "case2", "--cache", "/proc/auvrac-cache", "--out", tmp_path / "o"), "AUVRAC_CACHE"),
        (("check", "--points", "0"), "at least 1"),
        (("simulate", "no-such-scenario"), "shipped scenario"),
        (("simulate", scenario(tmp_path, name='"x"', rtol="1e-300")), "rtol"),
        (("simulate", scenario(tmp_path, name='"y"', duration="1e6")), "output points"),
    ]
    for args, words in cases:
        proc = cli(*args, cache=tmp_path / "cache")
        assert proc.returncode == 2, (args, proc.stderr)
        assert words in proc.stderr and "Traceback" not in proc.stderr, (args, proc.stderr)
    assert not (tmp_path / "rep").exists() and not (tmp_path / "o").exists()


# -- 10. vehicle mistakes, named at load time ------------------------------------------------------

REMUS_LINES = {
    "name-with-space": ({"name": '"my vehicle"'}, "name"),
    "name-starts-with-digit": ({"name": '"9fish"'}, "name"),
    "name-double-separator": ({"name": '"a--b"'}, "name"),
    "cg-a-kilometre-away": ({"r_g": "[1000.0, 0.0, 0.0]"}, "rigid_body.r_g"),
    "mass-1e300": ({"mass": "1e300"}, "rigid_body.mass"),
    "added-mass-1e300": ({"X_udot": "-1e300"}, "hydrodynamics.added_mass.X_udot"),
    "damping-1e300": ({'"X_u|u|"': "-1e300"}, "hydrodynamics.damping.X_u|u|"),
}


@pytest.mark.parametrize("case", REMUS_LINES)
def test_vehicle_mistakes_are_named_at_load(tmp_path, case):
    lines, key = REMUS_LINES[case]
    text = Path(vehicle_path("remus100")).read_text()
    for k, v in lines.items():
        text = re.sub(rf"^{re.escape(k)} = .*$", f"{k} = {v}", text, count=1, flags=re.MULTILINE)
    path = tmp_path / "v.toml"
    path.write_text(text)
    started = time.monotonic()
    proc = cli("check", path)
    assert proc.returncode == 2, proc.stderr
    assert f"[{key}]" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert "derived" not in proc.stdout       # refused at load, before any derivation
    assert time.monotonic() - started < 120


def test_file_encodings_and_misspelt_tables(tmp_path):
    from auvrac.core.vehicle import load_vehicle

    original = Path(vehicle_path("remus100")).read_bytes()
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + original)
    assert load_vehicle(bom).nominal_values() == load_vehicle("remus100").nominal_values()
    latin = tmp_path / "latin.toml"
    latin.write_bytes(original.replace(b'description = "', b'description = "caf\xe9 ', 1))
    table = tmp_path / "table.toml"
    table.write_bytes(original.replace(b"[rigid_body.inertia]", b"[rigid_body.inertai]"))
    for path, words in ((latin, ["UTF-8", "line"]), (table, ["unknown", "inertai", "inertia"])):
        proc = cli("check", path)
        assert proc.returncode == 2 and all(w in proc.stderr for w in words), proc.stderr


# -- 12. file modes and temporaries ---------------------------------------------------------------


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_output_files_follow_the_umask(warm, tmp_path, umask, mode):
    out = tmp_path / "out"
    proc = cli("simulate", "--no-figures", scenario(tmp_path, duration="5.0"), "--out", out, umask=umask)
    assert proc.returncode == 0, proc.stderr
    assert {p.stat().st_mode & 0o777 for p in out.iterdir()} == {mode}
    assert out.stat().st_mode & 0o777 == mode | ((mode & 0o444) >> 2)     # r -> x for folders


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_figures_follow_the_umask(tmp_path, umask, mode):
    # a figure is drawn into a private temporary (mkstemp: 0600) and renamed: it gets the umask's mode
    import matplotlib.pyplot as plt

    from auvrac.runtime.plots import save_figure

    old = os.umask(umask)
    try:
        path = save_figure(plt.figure(), tmp_path / "fig.png")
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == mode


def test_stale_temporaries_are_removed(private_cache):
    lib = private_cache / "lib"
    stale, fresh = lib / ".libremus100_model_x.so.abc.tmp", lib / ".libremus100_model_x.so.def.tmp"
    stale.write_bytes(b"left by a killed compile")
    fresh.write_bytes(b"a compile under way")
    two_hours_ago = time.time() - 7200
    os.utime(stale, (two_hours_ago, two_hours_ago))
    proc = cli("generate", "remus100", cache=private_cache)
    assert proc.returncode == 0, proc.stderr
    assert not stale.exists() and fresh.exists()


def test_ctrl_c_inside_simulate_keeps_the_run_up_to_there(ensured):
    # The same path in-process: a KeyboardInterrupt raised while integrating (here from the
    # progress callback, as Python raises it from SIGINT) ends the run with status -2.
    from auvrac.runtime.simulate import simulate

    sc = ensured(load_scenario("case1-rho1")).replace_run(duration=40.0)
    calls = []

    def progress(t, t_end):
        calls.append(t)
        raise KeyboardInterrupt

    r = simulate(sc, progress=progress)
    assert calls and r.status == -2 and "Interrupted (Ctrl-C)" in r.message
    from auvrac.runtime.result import STATUS

    assert STATUS[r.status] == "interrupted" and STATUS[0] == "success" and len(STATUS) == 7
    assert 0 < r.t[-1] < 40.0 and r.t[-1] == pytest.approx(calls[0])
    assert np.all(np.isfinite(r.y))


def test_a_file_checked_before_is_read_again_whenever_it_changed(tmp_path, monkeypatch):
    # build._sha256 keeps digests by (path, inode, size, mtime, ctime); a file changed within a clock
    # tick of its reading (same size, same times) is never kept, so a damaged library is always seen
    import auvrac.core.file_identity as file_identity
    import auvrac.runtime.build as build

    path = tmp_path / "lib.so"
    path.write_bytes(b"a" * 1000)
    first = build._sha256(path)
    path.write_bytes(b"b" * 1000)                       # same size, at once: read again
    assert build._sha256(path) == hashlib.sha256(b"b" * 1000).hexdigest() != first
    monkeypatch.setattr(file_identity, "RACY_NS", -1)   # as if the file were old: kept
    assert build._sha256(path) == hashlib.sha256(b"b" * 1000).hexdigest()
    real_open = open
    monkeypatch.setattr("builtins.open", lambda *a, **k: pytest.fail("read again"))
    assert build._sha256(path) == hashlib.sha256(b"b" * 1000).hexdigest()   # from the digests kept
    monkeypatch.setattr("builtins.open", real_open)
    path.write_bytes(b"c" * 999)                        # another size
    assert build._sha256(path) == hashlib.sha256(b"c" * 999).hexdigest()
    replaced = tmp_path / "other.so"
    replaced.write_bytes(b"e" * 999)
    os.replace(replaced, path)                          # another inode
    assert build._sha256(path) == hashlib.sha256(b"e" * 999).hexdigest()
