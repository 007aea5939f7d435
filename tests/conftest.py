"""Shared fixtures: derived models are cached for the session."""

from __future__ import annotations

import functools

import pytest

from auvrac.derive.checks import NumericModel
from auvrac.derive.model import body_model, earth_model
from auvrac.derive.regressor import regressor
from auvrac.vehicle import load_vehicle, shipped_vehicles

VEHICLES = shipped_vehicles()


@functools.cache
def derived(name: str, part: str):
    """(vehicle, body, earth, regressor or None) for a shipped vehicle."""
    vehicle = load_vehicle(name)
    body = body_model(vehicle, part)
    earth = earth_model(body)
    reg = regressor(earth, vehicle.controller.adapted) if part == "controller" else None
    return vehicle, body, earth, reg


@functools.cache
def numeric(name: str, part: str) -> NumericModel:
    _, _, earth, reg = derived(name, part)
    return NumericModel(earth, reg)


@pytest.fixture(params=VEHICLES)
def vehicle_name(request) -> str:
    return request.param
