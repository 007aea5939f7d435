"""Vehicle files: the shipped ones load with their sources' numbers; bad ones fail clearly."""

import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from auvrac.core.errors import VehicleFileError
from auvrac.core.vehicle import load_vehicle, shipped_vehicles, vehicle_path


def test_shipped_vehicles():
    assert set(shipped_vehicles()) >= {"nps-auv2", "bluerov2-heavy", "remus100"}
    for name in shipped_vehicles():
        v = load_vehicle(name)
        assert v.source and v.name == name


def test_nps_auv2_mass_matrix_matches_the_1994_file():
    # The 1994 MSS file hard-codes inv(M) to four significant figures; ours must agree.
    v = load_vehicle("nps-auv2")
    M = v.rigid_body_mass_matrix() + v.added_mass_matrix()
    np.testing.assert_allclose(np.diag(M), [6020.3, 9548.7, 23319.8, 4129.0, 49133.6, 20696.3], rtol=1e-4)
    Minv_1994 = np.array([
        [1.662e-4, 1.846e-10, 1.303e-7, 3.726e-9, -1.132e-6, 7.320e-10],
        [1.846e-10, 1.052e-4, 3.843e-10, 9.638e-6, -3.340e-9, 2.368e-6],
        [1.303e-7, 3.843e-10, 4.315e-5, 7.757e-9, -2.357e-6, 1.524e-9],
        [3.726e-9, 9.638e-6, 7.757e-9, 2.431e-4, -6.742e-8, -7.740e-7],
        [-1.132e-6, -3.340e-9, -2.357e-6, -6.742e-8, 2.049e-5, -1.324e-8],
        [7.320e-10, 2.368e-6, 1.524e-9, -7.740e-7, -1.324e-8, 4.838e-5]])
    np.testing.assert_allclose(np.linalg.inv(M), Minv_1994, rtol=6e-4)


def test_nps_auv2_primed_to_dimensional():
    v = load_vehicle("nps-auv2")
    # VEHICLES.md, rho = 1000: X_udot = -565.7 kg, ..., N_rdot = -7109.3 kg m^2.
    expected = {"X_udot": -565.7, "Y_vdot": -4094.1, "Z_wdot": -17865.2, "K_pdot": -2091.0,
                "M_qdot": -35546.6, "N_rdot": -7109.3}
    for name, value in expected.items():
        assert v.added_mass[name] == pytest.approx(value, rel=1e-4)


def test_bluerov2_allocation_matches_the_published_matrix():
    B = load_vehicle("bluerov2-heavy").thrusters.allocation()
    table = np.array([
        [.7071, .7071, -.7071, -.7071, 0, 0, 0, 0],
        [-.7071, .7071, -.7071, .7071, 0, 0, 0, 0],
        [0, 0, 0, 0, -1, -1, -1, -1],
        [.0601, -.0601, .0601, -.0601, -.218, .2178, -.2176, .218],
        [.0601, .0601, -.0601, -.0601, .120, .1204, -.1208, -.120],
        [-.1888, .1887, .1886, -.1888, 0, 0, 0, 0]])
    np.testing.assert_allclose(B, table, atol=6e-5)
    assert np.linalg.matrix_rank(B) == 6


BASE = Path(vehicle_path("bluerov2-heavy")).read_text()


def write(tmp_path, text, name="broken.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def error_of(tmp_path, text) -> VehicleFileError:
    path = write(tmp_path, text)
    with pytest.raises(VehicleFileError) as info:
        load_vehicle(path)
    message = str(info.value)
    assert str(path) in message and "Fix:" in message
    return info.value


@pytest.mark.parametrize("edit, key, words", [
    (("Y_vdot = -7.12", "Y_vdott = -7.12"), "hydrodynamics.added_mass.Y_vdott", "not an added-mass"),
    (('"X_u|u|" = -141.0', '"X_u|uu" = -141.0'), "hydrodynamics.damping.X_u|uu", "not a velocity-derivative"),
    (("mass = 13.5 ", "masss = 13.5 "), "rigid_body.mass", "missing"),
    (("Iz = 0.37", "Iz = \"0.37\""), "rigid_body.inertia.Iz", "must be a number"),
    (("X_udot = -6.36", "X_udot = 6.36"), "hydrodynamics.added_mass.X_udot", "is positive"),
    (("buoyancy = 131.59", "buoyancy = 120.0"), "rigid_body.buoyancy", "differs from the weight"),
    (("Ixy = 0.0", "Ixy = 0.5"), "rigid_body.inertia", "not positive definite"),
    (('adapted = ["X_udot"', 'adapted = ["X_udoot"'), "controller.adapted", "not in controller"),
    (('units = "dimensional"', 'units = "metric"'), "hydrodynamics.units", "must be one of"),
])
def test_bad_vehicle_files_name_key_and_fix(tmp_path, edit, key, words):
    old, new = edit
    assert old in BASE
    err = error_of(tmp_path, BASE.replace(old, new, 1))
    assert err.key == key, str(err)
    assert words in str(err)


def test_unknown_key(tmp_path):
    err = error_of(tmp_path, BASE.replace("[rigid_body]\n", "[rigid_body]\ncolour = 1\n", 1))
    assert err.key == "rigid_body.colour" and "not a known key" in str(err)


def test_unbalanced_vehicle_needs_the_flag(tmp_path):
    text = BASE.replace("buoyancy = 131.59", "buoyancy = 120.0\nallow_unbalanced = true", 1)
    assert load_vehicle(write(tmp_path, text)).buoyancy == 120.0


def test_added_mass_partners_must_agree(tmp_path):
    text = BASE.replace("N_rdot = -0.222", "N_rdot = -0.222\nY_rdot = 0.01\nN_vdot = 0.02", 1)
    err = error_of(tmp_path, text)
    assert "symmetric partner" in str(err)


def test_non_psd_added_mass_is_caught(tmp_path):
    text = BASE.replace("N_rdot = -0.222", "N_rdot = -0.222\nY_rdot = 5.0", 1)
    assert "positive semi-definite" in str(error_of(tmp_path, text))


def test_syntax_error(tmp_path):
    err = error_of(tmp_path, BASE.replace("mass = 13.5", "mass = = 13.5", 1))
    assert "not valid TOML" in str(err)


def test_missing_file_and_unknown_name(tmp_path):
    with pytest.raises(VehicleFileError, match="does not exist"):
        load_vehicle(tmp_path / "nope.toml")
    with pytest.raises(VehicleFileError, match=re.escape("nps-auv2")):
        load_vehicle("nps_auv2")


def test_primed_degree_one_needs_speed(tmp_path):
    text = Path(vehicle_path("nps-auv2")).read_text().replace("N_ur = -1.6e-2", "N_ur = -1.6e-2\nX_u = -0.01")
    assert "reference speed" in str(error_of(tmp_path, text))


def _variant(tmp_path, text: str, name: str = "variant.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_extends_merges_tables_and_keeps_the_rest_of_the_base(tmp_path):
    path = _variant(tmp_path, '''
        extends = "bluerov2-heavy"
        name = "my-rov"
        description = "BlueROV2 Heavy, heavier, adapting two coefficients"
        [rigid_body]
        mass = 13.5
        weight = 132.0
        [controller]
        adapted = ["X_u|u|", "N_r|r|"]
        ''')
    v, base = load_vehicle(path), load_vehicle("bluerov2-heavy")
    assert v.name == "my-rov" and v.path == str(path)
    assert v.mass == 13.5 and v.weight == 132.0 != base.weight
    assert v.buoyancy == base.buoyancy and v.inertia == base.inertia   # merged, not replaced
    assert tuple(v.controller.adapted) == ("X_u|u|", "N_r|r|")
    assert v.controller.coefficients == base.controller.coefficients
    assert v.added_mass == base.added_mass and v.actuators.forward.tolist() == base.actuators.forward.tolist()
    # a relative path to the base, from the variant's folder; and a chain of two
    _variant(tmp_path, path.read_text().replace('"bluerov2-heavy"', '"variant.toml"').replace('"my-rov"', '"rov-b"')
             .replace("heavier", "heavier still"), "b.toml")
    assert load_vehicle(tmp_path / "b.toml").weight == 132.0


@pytest.mark.parametrize("text, key, words", [
    ('extends = "bluerov2-heavy"\ndescription = "x"\n', "name", "missing"),
    ('extends = "bluerov2-heavy"\nname = "bluerov2-heavy"\ndescription = "x"\n', "name", "the same as"),
    ('extends = "bluerov2-heavy"\nname = "a-rov"\n', "description", "missing"),
    ('extends = 3\nname = "a-rov"\ndescription = "x"\n', "extends", "must be a string"),
    ('extends = "variant.toml"\nname = "a-rov"\ndescription = "x"\n', "extends", "cycle"),
    ('extends = "no-such-vehicle"\nname = "a-rov"\ndescription = "x"\n', "", "neither a shipped vehicle nor a file"),
])
def test_bad_extends_names_key_and_fix(tmp_path, text, key, words):
    with pytest.raises(VehicleFileError) as info:
        load_vehicle(_variant(tmp_path, text))
    assert info.value.key == key and words in str(info.value), info.value


def test_extended_values_are_validated_like_any_other(tmp_path):
    path = _variant(tmp_path, '''
        extends = "bluerov2-heavy"
        name = "bad-rov"
        description = "a misspelt adapted coefficient"
        [controller]
        adapted = ["X_uu"]
        ''')
    with pytest.raises(VehicleFileError, match="X_uu"):
        load_vehicle(path)
