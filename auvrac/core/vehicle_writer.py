"""A vehicle file with some coefficients replaced, written as an edit of its base (comments kept).

Used by ``auvrac identify``: each replaced value is written in the base file's own units
(primed values divided by (rho/2) L^k U^n again, Fossen 2021 sec. 8.1) with a comment giving
its 95 % interval; ``name`` and ``source`` are replaced; the coefficients that could not be
determined join ``[unchecked]`` with the reason. The result is read back with the vehicle
loader before it replaces anything, and must give the values asked for.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from .errors import BadInputError
from .sname import parse_added_mass, parse_damping
from .vehicle_types import Vehicle

__all__ = ["write_vehicle_edit"]

_SECTIONS = {"hydrodynamics.added_mass": "added_mass", "hydrodynamics.damping": "damping",
             "hydrodynamics.cross_flow": "cross_flow"}
#: The cross-flow coefficients, listed in [unchecked] as cross_flow.NAME.
_CROSS_FLOW = ("Cd_y", "Cd_z")
_STRING = r'("""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\')'


def _toml_string(text: str) -> str:
    return '"""' + text.replace("\\", "\\\\").replace('"""', '\\"\\"\\"') + '"""'


def _file_value(vehicle, section: str, written: str, si: float) -> float:
    """``si`` in the file's units: primed coefficients divided by their (rho/2) L^k U^n again."""
    if section == "cross_flow":
        return si
    import tomllib

    hydro = tomllib.loads(Path(vehicle.path).read_text()).get("hydrodynamics", {})
    if hydro.get("units") != "primed":
        return si
    rho, length, speed = vehicle.rho, hydro["length"], hydro.get("speed")
    if section == "added_mass":
        return si / (0.5 * rho * length ** parse_added_mass(written).prime_exponent())
    k, n = parse_damping(written).prime_exponents()
    return si / (0.5 * rho * length ** k * (speed ** n if n else 1.0))


def _key_of(section: str, written: str) -> str:
    return parse_added_mass(written).canonical if section == "added_mass" else written


def _replace_values(lines: list[str], vehicle, values: dict, notes: dict) -> set:
    section, done = None, set()
    assign = re.compile(r'^(\s*)("?)([^"=\s]+)\2(\s*=\s*)([-+0-9.eE]+)(.*)$')
    for k, line in enumerate(lines):
        header = re.match(r"^\s*\[([^\]]+)\]", line)
        if header:
            section = _SECTIONS.get(header.group(1).strip())
            continue
        m = assign.match(line) if section else None
        if not m:
            continue
        key = _key_of(section, m.group(3))
        if key in values:
            number = _file_value(vehicle, section, m.group(3), values[key])
            lines[k] = (f"{m.group(1)}{m.group(2)}{m.group(3)}{m.group(2)}{m.group(4)}{number:.6g}"
                        f"    # {notes.get(key, 'identified')}")
            done.add(key)
    return done


def _set_top(text: str, key: str, value: str) -> str:
    """Replace a top-level string ``key`` (before the first table)."""
    first = re.search(r"^\s*\[", text, re.MULTILINE)
    head, tail = (text[:first.start()], text[first.start():]) if first else (text, "")
    pattern = re.compile(rf"^{key}\s*=\s*{_STRING}", re.MULTILINE)
    if pattern.search(head):
        head = pattern.sub(lambda _: f"{key} = {value}", head, count=1)
    else:
        head = head.rstrip("\n") + f"\n{key} = {value}\n\n"
    return head + tail


def _set_unchecked(text: str, keys: list[str], note: str) -> str:
    table = re.search(r"^\[unchecked\][^\n]*\n(?:(?!\[).*(?:\n|$))*", text, re.MULTILINE)
    body = f"[unchecked]\nkeys = [{', '.join(repr(k).replace(chr(39), chr(34)) for k in keys)}]\nnote = " \
           f"{_toml_string(note)}\n\n"
    if table:
        return text[:table.start()] + body + text[table.end():]
    first = re.search(r"^\s*\[", text, re.MULTILINE)
    return text[:first.start()] + body + text[first.start():] if first else text + "\n" + body


def write_vehicle_edit(base: Vehicle, out: str | os.PathLike, name: str, source: str, values: dict[str, float],
                       notes: dict[str, str], unchecked: dict[str, str]) -> Path:
    """Write ``out``: the base vehicle file with ``values`` (SI) in place, checked by loading it.

    Parameters
    ----------
    base : Vehicle
        The vehicle file edited.
    out : path
    name : str
        The new vehicle's name.
    source : str
        Its new ``source`` (the base's is kept by the caller if wanted).
    values : dict of str to float
        Coefficients by name (added mass by any SNAME spelling's canonical name), SI.
    notes : dict of str to str
        A comment for each value's line.
    unchecked : dict of str to str
        Keys for ``[unchecked]`` and why (the base's own unchecked keys are kept).

    Raises
    ------
    BadInputError
        If a coefficient is not written in the base file, or the written file does not read back
        with the values.
    """
    from .output_paths import check_outside_package
    from .vehicle import load_vehicle

    out = Path(out)
    check_outside_package(out, "identified vehicle file")
    lines = Path(base.path).read_text().splitlines()
    done = _replace_values(lines, base, values, notes)
    missing = sorted(set(values) - done)
    if missing:
        raise BadInputError(f"{', '.join(missing)} are not written in {base.path}",
                            "identify the coefficients the base file gives (its [hydrodynamics] tables)")
    text = "\n".join(lines) + "\n"
    text = _set_top(text, "name", f'"{name}"')
    text = _set_top(text, "source", _toml_string(source))
    unchecked = {(f"cross_flow.{k}" if k in _CROSS_FLOW else k): why for k, why in unchecked.items()}
    keys = list(dict.fromkeys([*(k for k in base.unchecked if k not in values), *unchecked]))
    if keys:
        import tomllib

        earlier = tomllib.loads(Path(base.path).read_text()).get("unchecked", {}).get("note", "")
        reasons = "; ".join(f"{k}: {why}" for k, why in unchecked.items())
        text = _set_unchecked(text, keys, (reasons + ". " if reasons else "")
                              + (f"From the base file: {earlier}" if earlier else ""))
    tmp = out.with_name(f".{out.stem}.tmp.toml")
    tmp.write_text(text)
    try:
        written = load_vehicle(tmp)
        got = written.nominal_values()
        wrong = [k for k, v in values.items() if abs(got[k] - v) > 1e-5 * max(abs(v), 1e-12)]
        if wrong:
            raise BadInputError(f"the written file gives {', '.join(wrong)} otherwise than identified",
                                "report this with the base vehicle file")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out
