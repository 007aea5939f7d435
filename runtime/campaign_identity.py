"""What a campaign's rows belong to: its identity, recorded in the output folder and in every row.

The identity is a SHA-256 over the parts that decide a run's numbers:

============  ==========================================================
part          what
============  ==========================================================
``campaign``  the campaign file's document (canonical JSON)
``base``      the base scenario's document
``vehicle``   the base vehicle's document (``extends`` resolved)
``values``    every factor's values over the runs (the designs expanded)
``options``   settle time, the Lyapunov margin on or off, trajectories kept
``code``      the closed loop's and the model's generated code, auvrac's version
============  ==========================================================

``DIR/campaign.json`` holds it with its parts; ``--resume`` refuses a folder whose
identity differs and says which parts differ, and every row carries the identity, so
that a row of another campaign (copied in, or left by an older version) is run
again, never taken for this campaign's.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from auvrac.core.errors import OutputPathError

if TYPE_CHECKING:
    from .campaign_file import Campaign

__all__ = ["campaign_identity", "check_folder", "write_manifest", "MANIFEST", "PART_NAMES"]

MANIFEST = "campaign.json"
PART_NAMES = {"campaign": "the campaign file", "base": "the base scenario", "vehicle": "the vehicle file",
              "values": "the factors' values", "options": "the options (--no-lyapunov, --keep-trajectories)",
              "code": "the generated code or auvrac's version"}


def _digest(value) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()


def campaign_identity(campaign: Campaign, options: dict, code: dict) -> dict:
    """The identity of ``campaign`` run with ``options`` by ``code``: ``{"identity", "parts"}``.

    Parameters
    ----------
    campaign : Campaign
    options : dict
        ``settle_time`` (s), ``lyapunov``, ``keep_every``.
    code : dict
        The closed loop's and the model's manifest hashes and auvrac's version.
    """
    from auvrac.core.vehicle import vehicle_document

    values = hashlib.sha256()
    for key in sorted(campaign.values):
        values.update(key.encode())
        values.update(np.ascontiguousarray(campaign.values[key], dtype=float).tobytes())
    parts = {"campaign": _digest(campaign.document), "base": _digest(campaign.base.document),
             "vehicle": _digest(vehicle_document(campaign.base.vehicle)), "values": values.hexdigest(),
             "options": _digest(options), "code": _digest(code)}
    return {"identity": _digest(parts), "parts": parts, "options": options}


def _read(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def check_folder(out: Path, identity: dict, resume: bool, has_runs: bool) -> None:
    """Refuse ``out`` unless it is new, or (with ``resume``) holds this same campaign.

    Parameters
    ----------
    out : Path
        The campaign's folder.
    identity : dict
        :func:`campaign_identity`.
    resume : bool
    has_runs : bool
        Whether ``out/runs`` holds any row.
    """
    recorded = _read(out / MANIFEST) if (out / MANIFEST).exists() else None
    if not resume:
        if has_runs or recorded is not None:
            raise OutputPathError(f"{out} holds a campaign already", "pass --resume to continue it, or choose "
                                  "another --out")
        return
    if recorded is None:
        if has_runs:
            raise OutputPathError(f"{out} holds runs but no {MANIFEST} saying which campaign they belong to",
                                  "choose another --out (the runs cannot be told apart from another campaign's)")
        return
    if recorded.get("identity") != identity["identity"]:
        theirs = recorded.get("parts", {})
        differ = [PART_NAMES[k] for k in identity["parts"] if theirs.get(k) != identity["parts"][k]]
        raise OutputPathError(f"{out} holds another campaign: {', '.join(differ) or 'its identity'} differ"
                              f"{'s' if len(differ) == 1 else ''} from this one's; nothing was run",
                              "give the changed campaign another --out, or remove the folder to start again")


def write_manifest(out: Path, identity: dict, name: str, size: int) -> None:
    """Record ``identity`` in ``out/campaign.json`` (atomically).

    Parameters
    ----------
    out : Path
    identity : dict
    name : str
        The campaign's name.
    size : int
        Its number of runs.
    """
    from .build import atomic_write

    atomic_write(out / MANIFEST, json.dumps({"format": 1, "campaign": name, "runs": size, **identity}, indent=1))
