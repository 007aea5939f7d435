"""Named layouts of the vectors that generated code takes and returns.

A :class:`Layout` says, for one flat vector (the closed loop's state ``x``,
its parameters ``p``, its input ``u``, ...), which named block sits where,
with its shape, how a matrix is packed, its unit and what it means. derive
builds it next to the symbols and writes it into the manifest; the runtime
reads it back and fills or slices every vector by name through it, so that
no offset, order or packing is known anywhere else.

Packings of a block of shape (r, c):

- ``"vector"``: r * c entries in row-major order (a column when c = 1);
- ``"symmetric"``: the upper triangle of a symmetric r x r matrix, row by
  row (r (r + 1) / 2 entries);
- ``"matrix"``: all r * c entries, row by row.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import StaleCodeError

__all__ = ["Block", "Layout", "PACKINGS"]

PACKINGS = ("vector", "symmetric", "matrix")


@dataclass(frozen=True)
class Block:
    """One named block of a flat vector.

    Attributes
    ----------
    name : str
        E.g. ``"eta"``, ``"K"``, ``"gain.rho"``, ``"plant"``.
    offset : int
        First index in the flat vector.
    shape : tuple of int
        Shape of the value the block holds, e.g. ``(6,)`` or ``(6, 6)``.
    packing : str
        One of :data:`PACKINGS`.
    unit : str
    description : str
    elements : tuple of str
        Names of the flat entries, in order (e.g. the plant's parameter names).
    """

    name: str
    offset: int
    shape: tuple[int, ...]
    packing: str
    unit: str
    description: str
    elements: tuple[str, ...]

    @cached_property
    def size(self) -> int:
        """Number of flat entries."""
        if self.packing == "symmetric":
            n = self.shape[0]
            return n * (n + 1) // 2
        return int(np.prod(self.shape)) if self.shape else 1

    @cached_property
    def slice(self) -> slice:
        """Where the block sits in the flat vector."""
        return slice(self.offset, self.offset + self.size)

    def pack(self, value) -> np.ndarray:
        """Flat entries of ``value`` (array of :attr:`shape`)."""
        arr = np.asarray(value, dtype=float)
        if arr.shape != tuple(self.shape) and not (arr.size == 1 and self.size == 1):
            raise ValueError(f"block {self.name!r} has shape {tuple(self.shape)}, got {arr.shape}")
        if self.packing == "symmetric":
            n = self.shape[0]
            if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
                raise ValueError(f"block {self.name!r} must be symmetric")
            return arr[np.triu_indices(n)]
        return arr.reshape(-1)

    def unpack(self, flat: np.ndarray) -> np.ndarray:
        """The value of the block from flat entries; a trailing axis (e.g. time) is kept."""
        flat = np.asarray(flat)
        tail = flat.shape[1:]
        if self.packing == "symmetric":
            n = self.shape[0]
            out = np.zeros((n, n, *tail))
            iu = np.triu_indices(n)
            out[iu] = flat
            out[(iu[1], iu[0])] = flat
            return out
        return flat.reshape(*self.shape, *tail) if self.shape else flat.reshape(tail)

    def to_json(self) -> dict:
        """JSON-able description."""
        return {"name": self.name, "offset": self.offset, "shape": list(self.shape), "packing": self.packing,
                "unit": self.unit, "description": self.description, "elements": list(self.elements)}


@dataclass(frozen=True)
class Layout:
    """The blocks of one flat vector, in order.

    Attributes
    ----------
    vector : str
        Name of the vector (``"x"``, ``"p"``, ``"u"``, ...).
    blocks : tuple of Block
    """

    vector: str
    blocks: tuple[Block, ...]

    @cached_property
    def size(self) -> int:
        """Length of the flat vector."""
        return sum(b.size for b in self.blocks)

    @property
    def names(self) -> list[str]:
        """Block names, in order."""
        return [b.name for b in self.blocks]

    @cached_property
    def _by_name(self) -> dict[str, Block]:
        """The blocks by name (looked up at every output of a sampled run)."""
        index: dict[str, Block] = {}
        for b in self.blocks:
            index.setdefault(b.name, b)          # (the first of a name, as a search in order finds)
        return index

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def block(self, name: str) -> Block:
        """The block called ``name``."""
        found = self._by_name.get(name)
        if found is not None:
            return found
        raise StaleCodeError(f"the generated {self.vector!r} vector has no block {name!r} (it has "
                             f"{', '.join(self.names)})",
                             "regenerate the code with this auvrac (`auvrac generate VEHICLE --force`)")

    def slice(self, name: str) -> slice:
        """Where block ``name`` sits."""
        return self.block(name).slice

    def get(self, flat: np.ndarray, name: str) -> np.ndarray:
        """Block ``name`` of ``flat`` (first axis), unpacked to its shape."""
        return self.block(name).unpack(np.asarray(flat)[self.slice(name)])

    def element_names(self) -> list[str]:
        """Names of every flat entry, in order."""
        return [e for b in self.blocks for e in b.elements]

    def pack(self, values: Mapping[str, object]) -> np.ndarray:
        """The flat vector from values by block name; every block must be given.

        Raises
        ------
        StaleCodeError
            If a block is missing (the code needs something the caller does not know) or a
            name is unknown (the code lacks something the caller provides).
        """
        missing = [b.name for b in self.blocks if b.name not in values]
        unknown = sorted(set(values) - self._by_name.keys())
        if missing or unknown:
            problem = []
            if missing:
                problem.append(f"needs {', '.join(missing)}, which were not given")
            if unknown:
                problem.append(f"has no {', '.join(unknown)}")
            raise StaleCodeError(f"the generated {self.vector!r} vector " + " and ".join(problem),
                                 "regenerate the code (`auvrac generate VEHICLE --force`) so that it "
                                 "matches this auvrac")
        out = np.empty(self.size)
        for b in self.blocks:
            out[b.slice] = b.pack(values[b.name])
        return out

    def to_json(self) -> dict:
        """JSON-able description (stored in the manifest)."""
        return {"vector": self.vector, "size": self.size, "blocks": [b.to_json() for b in self.blocks]}

    @classmethod
    def from_json(cls, data: Mapping) -> Layout:
        """Read a layout back from its JSON form, checking that the offsets tile the vector."""
        blocks = tuple(Block(name=b["name"], offset=int(b["offset"]), shape=tuple(b["shape"]),
                             packing=b["packing"], unit=b["unit"], description=b["description"],
                             elements=tuple(b["elements"])) for b in data["blocks"])
        layout = cls(data["vector"], blocks)
        offset = 0
        for b in blocks:
            if b.offset != offset or b.packing not in PACKINGS or len(b.elements) != b.size:
                raise StaleCodeError(f"the manifest's layout of {layout.vector!r} is inconsistent at block "
                                     f"{b.name!r}", "regenerate the code (`auvrac generate VEHICLE --force`)")
            offset += b.size
        if offset != int(data["size"]):
            raise StaleCodeError(f"the manifest's layout of {layout.vector!r} does not add up",
                                 "regenerate the code (`auvrac generate VEHICLE --force`)")
        return layout
