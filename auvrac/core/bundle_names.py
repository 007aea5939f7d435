"""Names and structures of generated bundles, shared by derive and runtime.

A bundle's *structure* is what its code depends on besides the numbers: the
runtime compares it with the manifest's before it runs anything, and derive
writes it into the manifest. Both compute it here, so they cannot disagree.
"""

from __future__ import annotations

from auvrac.core.errors import VehicleFileError
from auvrac.core.vehicle import Vehicle

__all__ = ["SEA_COMPONENTS", "c_name", "model_bundle_name", "model_structure", "closed_loop_bundle_name",
           "closed_loop_structure"]


#: Components of an irregular sea in a closed loop's generated code (derive/waves.py); a scenario
#: may use fewer (the others get zero amplitude).
SEA_COMPONENTS = 24


def c_name(text: str) -> str:
    """A C identifier from a vehicle or bundle name (``nps-auv2`` -> ``nps_auv2``).

    Parameters
    ----------
    text : str
    """
    out = "".join(ch if ch.isalnum() else "_" for ch in text)
    return out if not out[0].isdigit() else f"_{out}"


def model_bundle_name(vehicle_name: str) -> str:
    """Name of a vehicle's model bundle (``nps_auv2_model``).

    Parameters
    ----------
    vehicle_name : str
    """
    return f"{c_name(vehicle_name)}_model"


def model_structure(vehicle: Vehicle) -> dict:
    """What the model bundle of ``vehicle`` is generated from (numbers excluded).

    Parameters
    ----------
    vehicle : Vehicle
    """
    return {"kind": "model", "vehicle": vehicle.structure(),
            "theta_p": list(vehicle.controller.adapted)}


def closed_loop_bundle_name(vehicle_name: str, law: str, actuated: bool = False, sea: bool = False) -> str:
    """Name of a closed-loop bundle (``nps_auv2_theorem2``, ``nps_auv2_remark5_actuated``).

    Parameters
    ----------
    vehicle_name : str
        vehicle name, e.g. ``nps-auv2``
    law : str
        controller law, e.g. ``remark5``
    actuated : bool
        With the vehicle's actuators (allocation, limits, lags) between the law and the plant.
    sea : bool
        With an irregular sea's wave kinematics.
    """
    return f"{c_name(vehicle_name)}_{c_name(law)}" + ("_actuated" if actuated else "") + ("_sea" if sea else "")


def closed_loop_structure(vehicle: Vehicle, law: str, actuated: bool = False, sea: bool = False) -> dict:
    """What the closed loop of ``vehicle`` under ``law`` is generated from.

    Parameters
    ----------
    vehicle : Vehicle
    law : str
        controller law
    actuated : bool
        With the vehicle's actuators.
    sea : bool
        With an irregular sea's wave kinematics.
    """
    out = {"kind": "closed_loop", "law": law, "vehicle": vehicle.structure(),
           "theta_p": list(vehicle.controller.adapted)}
    if actuated:
        if vehicle.actuators is None:
            raise VehicleFileError(vehicle.path, "actuators", "is missing: the run asks for the vehicle's actuators",
                                   "add an [actuators] block (docs/formats.md) or set [plant] actuators = false")
        out["actuators"] = {"kind": vehicle.actuators.kind, "names": list(vehicle.actuators.names)}
    if sea:
        out["sea"] = True
    return out
