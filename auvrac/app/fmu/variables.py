"""The variables of an FMU and its ``modelDescription.xml`` (FMI 2.0).

A :class:`VariableTable` lays out groups of scalars (a group is a vector such as eta, named
``eta[1]`` .. ``eta[6]`` as FMI's array convention writes them) in one array per base type,
Real and Integer. The value reference of a scalar is its index in its type's array, which
is also where the generated C keeps it (``r[vr]`` or ``i[vr]``), so the C wrapper and the
XML cannot disagree. Each group's offset becomes a ``#define`` for the C.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET

import numpy as np

__all__ = ["Group", "VariableTable", "model_description"]


@dataclasses.dataclass(frozen=True)
class Group:
    """Scalars of one meaning, laid out together.

    Attributes
    ----------
    key : str
        C name of its offset (``OFF_<KEY>``).
    names : tuple of str
        FMI name of each scalar.
    causality, variability : str
        FMI 2.0 attributes (``input``, ``output``, ``parameter``, ``local``; ``continuous``,
        ``discrete``, ``fixed``, ``tunable``).
    initial : str or None
        ``exact``, ``calculated`` or None (FMI's default for the combination).
    start : ndarray or None
        Start values (required for inputs, parameters and ``exact`` variables).
    unit : str or tuple of str
        One unit for the group, or one per scalar ('' for none).
    description : str or tuple of str
        One for the group, or one per scalar.
    kind : str
        ``Real`` or ``Integer``.
    derivative_of : str or None
        For a state derivative: the key of the state group it differentiates.
    """

    key: str
    names: tuple[str, ...]
    causality: str
    variability: str
    initial: str | None = None
    start: np.ndarray | None = None
    unit: str | tuple[str, ...] = ""
    description: str | tuple[str, ...] = ""
    kind: str = "Real"
    derivative_of: str | None = None

    def __post_init__(self):
        if self.start is not None and np.asarray(self.start).size != len(self.names):
            raise ValueError(f"group {self.key}: {np.asarray(self.start).size} start values for "
                             f"{len(self.names)} names")

    def unit_of(self, k: int) -> str:
        return self.unit if isinstance(self.unit, str) else self.unit[k]

    def doc_of(self, k: int) -> str:
        return self.description if isinstance(self.description, str) else self.description[k]


def vector(key: str, name: str, count: int, **kw) -> Group:
    """A group named ``name[1]`` .. ``name[count]`` (``name`` alone when ``count`` is 1)."""
    names = (name,) if count == 1 else tuple(f"{name}[{k + 1}]" for k in range(count))
    return Group(key, names, **kw)


class VariableTable:
    """Groups laid out per base type; value reference = index in the type's array.

    Parameters
    ----------
    groups : list of Group
        In the order of ``ModelVariables``.
    """

    def __init__(self, groups: list[Group]) -> None:
        self.groups = list(groups)
        self.offsets: dict[str, int] = {}
        size = {"Real": 0, "Integer": 0}
        for g in self.groups:
            if g.key in self.offsets:
                raise ValueError(f"two groups {g.key}")
            self.offsets[g.key] = size[g.kind]
            size[g.kind] += len(g.names)
        self.n_real, self.n_int = size["Real"], size["Integer"]
        names = [n for g in self.groups for n in g.names]
        if len(set(names)) != len(names):
            raise ValueError("two variables of one name")

    def group(self, key: str) -> Group:
        return next(g for g in self.groups if g.key == key)

    def starts(self, kind: str) -> np.ndarray:
        """Every scalar's start value of ``kind`` (0 where it has none), by value reference."""
        out = np.zeros(self.n_real if kind == "Real" else self.n_int)
        for g in self.groups:
            if g.kind == kind and g.start is not None:
                out[self.offsets[g.key]:self.offsets[g.key] + len(g.names)] = np.asarray(g.start, float).ravel()
        return out

    def indices(self, key: str) -> list[int]:
        """1-based positions in ``ModelVariables`` of the group's scalars (as ``ModelStructure`` counts)."""
        position = 1
        for g in self.groups:
            if g.key == key:
                return list(range(position, position + len(g.names)))
            position += len(g.names)
        raise KeyError(key)

    def c_defines(self) -> str:
        """``#define OFF_KEY n`` and ``N_KEY n`` per group, and the array sizes."""
        lines = [f"#define N_REAL {max(self.n_real, 1)}", f"#define N_INT {max(self.n_int, 1)}"]
        for g in self.groups:
            lines.append(f"#define OFF_{g.key.upper()} {self.offsets[g.key]}")
            lines.append(f"#define N_{g.key.upper()} {len(g.names)}")
        return "\n".join(lines)


def _number(x: float) -> str:
    """A start value as xs:double (INF and -INF for the limits that are off)."""
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    return repr(float(x))


def _scalar(parent, g: Group, k: int, vr: int, derivative: int | None):
    attrs = {"name": g.names[k], "valueReference": str(vr), "causality": g.causality,
             "variability": g.variability}
    if g.doc_of(k):
        attrs["description"] = g.doc_of(k)
    if g.initial:
        attrs["initial"] = g.initial
    sv = ET.SubElement(parent, "ScalarVariable", attrs)
    typ = {}
    if g.kind == "Real" and g.unit_of(k):
        typ["unit"] = g.unit_of(k)
    if derivative is not None:
        typ["derivative"] = str(derivative)
    if g.start is not None:
        value = float(np.asarray(g.start, float).ravel()[k])
        typ["start"] = _number(value) if g.kind == "Real" else str(int(value))
    ET.SubElement(sv, g.kind, typ)


def model_description(table: VariableTable, header: dict, interface: tuple[str, dict],
                      experiment: dict | None = None, source_files: list[str] = ()) -> str:
    """``modelDescription.xml`` of the table.

    Parameters
    ----------
    table : VariableTable
    header : dict
        Attributes of ``fmiModelDescription`` beyond fmiVersion (modelName, guid, description,
        generationTool, numberOfEventIndicators).
    interface : (str, dict)
        ``("CoSimulation", attrs)`` or ``("ModelExchange", attrs)``.
    experiment : dict, optional
        ``DefaultExperiment`` attributes.
    source_files : list of str
        The C files under ``sources/`` an importer compiles to build the FMU from source.
    """
    root = ET.Element("fmiModelDescription", {"fmiVersion": "2.0", **header, "variableNamingConvention": "flat"})
    kind = ET.SubElement(root, interface[0], interface[1])
    if source_files:
        files = ET.SubElement(kind, "SourceFiles")
        for name in source_files:
            ET.SubElement(files, "File", {"name": name})
    units = sorted({g.unit_of(k) for g in table.groups if g.kind == "Real" for k in range(len(g.names))} - {""})
    if units:
        defs = ET.SubElement(root, "UnitDefinitions")
        for u in units:
            ET.SubElement(defs, "Unit", {"name": u})
    if experiment:
        ET.SubElement(root, "DefaultExperiment", {k: str(v) for k, v in experiment.items()})
    variables = ET.SubElement(root, "ModelVariables")
    for g in table.groups:
        state = table.indices(g.derivative_of) if g.derivative_of else None
        for k in range(len(g.names)):
            _scalar(variables, g, k, table.offsets[g.key] + k, None if state is None else state[k])
    structure = ET.SubElement(root, "ModelStructure")
    _structure(structure, table)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _structure(structure, table: VariableTable) -> None:
    """Outputs, Derivatives and InitialUnknowns (FMI 2.0 section 2.2.8); no dependencies listed,
    which FMI reads as 'depends on every known'."""
    outputs = [i for g in table.groups if g.causality == "output" for i in table.indices(g.key)]
    derivatives = [i for g in table.groups if g.derivative_of for i in table.indices(g.key)]
    initial = sorted({i for g in table.groups if (g.causality == "output" and g.initial != "exact")
                      or (g.derivative_of and g.initial != "exact") for i in table.indices(g.key)})
    for tag, items in (("Outputs", outputs), ("Derivatives", derivatives), ("InitialUnknowns", initial)):
        if items:
            block = ET.SubElement(structure, tag)
            for i in items:
                ET.SubElement(block, "Unknown", {"index": str(i)})
