"""Shared fixtures: plants are built once per session (building costs ~0.1 s)."""

from __future__ import annotations

import functools

import pytest

from armrobot.models import model
from armrobot.plant.system import Plant

MODELS = ("kinarm-exo", "kinarm-exo-4link")
SIDES = ("right", "left")


@functools.lru_cache(maxsize=None)
def plant(name: str, side: str = "right") -> Plant:
    """A cached plant of a bundled model."""
    return Plant(model(name, side))


@pytest.fixture(params=[(m, s) for m in MODELS for s in SIDES], ids=lambda p: f"{p[0]}-{p[1]}")
def model_side(request):
    return request.param
