"""Names and structures of generated bundles, shared by derive and runtime.

A bundle's *structure* is what its code depends on besides the numbers: the
runtime compares it with the manifest's before it runs anything, and derive
writes it into the manifest. Both compute it here, so they cannot disagree.
"""

from __future__ import annotations

from auvrac.vehicle import Vehicle

__all__ = ["c_name", "model_bundle_name", "model_structure", "closed_loop_bundle_name",
           "closed_loop_structure"]


def c_name(text: str) -> str:
    """A C identifier from a vehicle or bundle name (``nps-auv2`` -> ``nps_auv2``)."""
    out = "".join(ch if ch.isalnum() else "_" for ch in text)
    return out if not out[0].isdigit() else f"_{out}"


def model_bundle_name(vehicle_name: str) -> str:
    """Name of a vehicle's model bundle (``nps_auv2_model``)."""
    return f"{c_name(vehicle_name)}_model"


def model_structure(vehicle: Vehicle) -> dict:
    """What the model bundle of ``vehicle`` is generated from (numbers excluded)."""
    return {"kind": "model", "vehicle": vehicle.structure(),
            "theta_p": list(vehicle.controller.adapted)}


def closed_loop_bundle_name(vehicle_name: str, law: str) -> str:
    """Name of a closed-loop bundle (``nps_auv2_theorem2``).

    Parameters
    ----------
    vehicle_name : str
        vehicle name, e.g. ``nps-auv2``
    law : str
        controller law, e.g. ``remark5``
    """
    return f"{c_name(vehicle_name)}_{c_name(law)}"


def closed_loop_structure(vehicle: Vehicle, law: str) -> dict:
    """What the closed loop of ``vehicle`` under ``law`` is generated from.

    Parameters
    ----------
    vehicle : Vehicle
    law : str
        controller law
    """
    return {"kind": "closed_loop", "law": law, "vehicle": vehicle.structure(),
            "theta_p": list(vehicle.controller.adapted)}
