"""Strict reading of TOML tables: every key known, every type checked.

Standard library only, so that both stages can use it without depending on
each other: auvrac.derive reads vehicle files with it and auvrac.runtime
reads scenario files. Errors name the file, the dotted key and the fix; the
exception class is the caller's.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

__all__ = ["TableReader", "load_toml", "nesting_depth", "MAX_DEPTH"]


def load_toml(path: Path, error: Callable[..., Exception]) -> dict:
    """Parse a TOML file, turning a syntax error into ``error``.

    Parameters
    ----------
    path : Path
        File to read.
    error : callable
        Exception class taking ``(path, key, problem, fix)``.

    Returns
    -------
    dict
        The parsed document.
    """
    try:
        data = path.read_bytes()
    except IsADirectoryError as exc:
        raise error(str(path), "", "is a folder, not a file", "give the path of a .toml file") from exc
    except OSError as exc:
        raise error(str(path), "", f"cannot be read ({exc.strerror})",
                    "check the path, or use a shipped name") from exc
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]  # a UTF-8 byte-order mark, as some editors write: harmless, dropped
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise error(str(path), "", f"is not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line})",
                    "save the file as UTF-8 (TOML files must be UTF-8)") from exc
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(str(path), "", f"is not valid TOML ({exc})",
                    "correct the syntax at the line and column given") from exc
    except RecursionError:
        raise error(str(path), "", "nests arrays or tables too deeply to be read",
                    f"no auvrac file nests deeper than {MAX_DEPTH} levels") from None
    if nesting_depth(document) > MAX_DEPTH:
        raise error(str(path), "", f"nests arrays or tables more than {MAX_DEPTH} levels deep",
                    f"no auvrac file nests deeper than {MAX_DEPTH} levels: check the brackets")
    return document


#: Levels of nested tables and arrays a file may have (the deepest auvrac key, a thruster's position, has 5).
MAX_DEPTH = 16


def nesting_depth(value: Any) -> int:
    """Levels of nested dicts and lists in ``value`` (0 for a scalar), counted without recursion.

    Parameters
    ----------
    value : any
        A parsed TOML document or part of one.
    """
    deepest, stack = 0, [(value, 0)]
    while stack:
        item, depth = stack.pop()
        children = item.values() if isinstance(item, dict) else item if isinstance(item, list) else None
        if children is None:
            deepest = max(deepest, depth)
            continue
        deepest = max(deepest, depth + 1)
        if depth + 1 <= MAX_DEPTH:               # deeper than that is refused anyway
            stack.extend((child, depth + 1) for child in children)
    return deepest


class TableReader:
    """Typed access to one TOML table with a record of the keys read.

    Parameters
    ----------
    table : Mapping
        The TOML table.
    path : str
        File the table came from (for messages).
    prefix : str
        Dotted key of the table itself ("" for the document root).
    error : callable
        Exception class taking ``(path, key, problem, fix)``.
    """

    def __init__(self, table: Mapping[str, Any], path: str, prefix: str = "",
                 error: Callable[..., Exception] = ValueError) -> None:
        self.table = table
        self.path = path
        self.prefix = prefix
        self.error = error
        self._seen: set[str] = set()

    def key(self, name: str) -> str:
        """Dotted key of ``name`` in this table."""
        return f"{self.prefix}.{name}" if self.prefix else name

    def fail(self, name: str, problem: str, fix: str) -> Exception:
        """Build (not raise) the error for key ``name``."""
        return self.error(self.path, self.key(name) if name else self.prefix, problem, fix)

    def has(self, name: str) -> bool:
        """Whether the table contains ``name``."""
        return name in self.table

    def _misspelt(self, name: str) -> str | None:
        """A key of the table that is not known and looks like ``name``."""
        unknown = [k for k in self.table if k not in self._seen and k != name]
        close = difflib.get_close_matches(name, unknown, n=1, cutoff=0.75)
        return close[0] if close else None

    def _get(self, name: str, required: bool, what: str):
        self._seen.add(name)
        if name not in self.table:
            typo = self._misspelt(name) if required else None
            if typo is not None:
                raise self.fail(name, f"is missing (required: {what}); [{self.prefix or 'top level'}] has the "
                                f"unknown key {typo!r} instead, a misspelling of {name!r}?",
                                f"rename {typo} to {name}")
            if required:
                raise self.fail(name, f"is missing (required: {what})",
                                f"add `{name} = ...` to [{self.prefix or 'top level'}]")
            return None
        return self.table[name]

    def number(self, name: str, what: str, *, required: bool = True,
               positive: bool = False, nonnegative: bool = False) -> float | None:
        """A finite real number (TOML integer or float, not bool)."""
        value = self._get(name, required, what)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(name, f"must be a number ({what}), got {type(value).__name__} {value!r}",
                            "write a plain number without quotes")
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(name, f"must be finite, got {value}", "give a finite value")
        if positive and value <= 0:
            raise self.fail(name, f"must be > 0 ({what}), got {value}", "give a positive value")
        if nonnegative and value < 0:
            raise self.fail(name, f"must be >= 0 ({what}), got {value}", "give a non-negative value")
        return value

    def integer(self, name: str, what: str, *, required: bool = True,
                minimum: int | None = None) -> int | None:
        """An integer (not bool)."""
        value = self._get(name, required, what)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(name, f"must be an integer ({what}), got {value!r}",
                            "write a whole number")
        if minimum is not None and value < minimum:
            raise self.fail(name, f"must be >= {minimum}, got {value}", f"give at least {minimum}")
        return value

    def string(self, name: str, what: str, *, required: bool = True,
               choices: tuple[str, ...] | None = None) -> str | None:
        """A string, optionally one of ``choices``."""
        value = self._get(name, required, what)
        if value is None:
            return None
        if not isinstance(value, str):
            raise self.fail(name, f"must be a string ({what}), got {value!r}",
                            "put the value in double quotes")
        if choices is not None and value not in choices:
            raise self.fail(name, f"must be one of {', '.join(map(repr, choices))}, got {value!r}",
                            f"use one of {', '.join(choices)}")
        return value

    def boolean(self, name: str, what: str, *, required: bool = True) -> bool | None:
        """A boolean."""
        value = self._get(name, required, what)
        if value is None:
            return None
        if not isinstance(value, bool):
            raise self.fail(name, f"must be true or false ({what}), got {value!r}",
                            "write true or false without quotes")
        return value

    def vector(self, name: str, length: int, what: str, *, required: bool = True
               ) -> tuple[float, ...] | None:
        """A list of ``length`` finite numbers."""
        value = self._get(name, required, what)
        if value is None:
            return None
        if (not isinstance(value, list) or len(value) != length
                or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value)):
            raise self.fail(name, f"must be a list of {length} numbers ({what}), got {value!r}",
                            f"write e.g. `{name} = [{', '.join(['0.0'] * length)}]`")
        if not all(math.isfinite(v) for v in value):
            raise self.fail(name, "must contain finite numbers", "replace inf/nan")
        return tuple(float(v) for v in value)

    def matrix(self, name: str, columns: int, what: str, *, required: bool = True
               ) -> tuple[tuple[float, ...], ...] | None:
        """A list of rows, each a list of ``columns`` numbers."""
        value = self._get(name, required, what)
        if value is None:
            return None
        if not isinstance(value, list) or not value:
            raise self.fail(name, f"must be a non-empty list of rows ({what})",
                            f"write e.g. `{name} = [[...], [...]]`")
        rows = []
        for i, row in enumerate(value):
            if (not isinstance(row, list) or len(row) != columns
                    or any(isinstance(v, bool) or not isinstance(v, int | float) for v in row)):
                raise self.fail(name, f"row {i} must be a list of {columns} numbers, got {row!r}",
                                f"give {columns} numbers per row")
            rows.append(tuple(float(v) for v in row))
        return tuple(rows)

    def strings(self, name: str, what: str, *, required: bool = True) -> tuple[str, ...] | None:
        """A list of strings."""
        value = self._get(name, required, what)
        if value is None:
            return None
        if not isinstance(value, list) or any(not isinstance(v, str) for v in value):
            raise self.fail(name, f"must be a list of strings ({what}), got {value!r}",
                            f'write e.g. `{name} = ["a", "b"]`')
        return tuple(value)

    def table_of(self, name: str, what: str, *, required: bool = True) -> TableReader | None:
        """A sub-table, as a reader of its own."""
        value = self._get(name, required, what)
        if value is None:
            return None
        if not isinstance(value, dict):
            raise self.fail(name, f"must be a table ({what})", f"write it as [{self.key(name)}]")
        return TableReader(value, self.path, self.key(name), self.error)

    def mark(self, *names: str) -> None:
        """Mark keys as read that the caller reads by hand (e.g. arrays of tables)."""
        self._seen.update(names)

    def raw_items(self) -> list[tuple[str, Any]]:
        """All key/value pairs, marking every key as read (for name-keyed tables)."""
        self._seen.update(self.table)
        return list(self.table.items())

    def read_elsewhere(self, name: str) -> None:
        """Mark ``name`` as read (its value is validated by the caller, e.g. an array of tables)."""
        self._seen.add(name)

    def finish(self) -> None:
        """Raise on any key that was never read (unknown or misspelt)."""
        unknown = sorted(set(self.table) - self._seen)
        if unknown:
            known = sorted(self._seen)
            close = difflib.get_close_matches(unknown[0], known, n=1, cutoff=0.6)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise self.fail(unknown[0], "is not a known key"
                            + (f" (also unknown: {', '.join(unknown[1:])})" if unknown[1:] else ""),
                            f"{hint}remove it or correct the spelling; keys here are: {', '.join(known)}")
