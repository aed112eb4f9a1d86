"""Shared fixtures: the two shipped vehicles."""
import pytest

from glider_sim.engine.vehicle import config_path, load_vehicle


@pytest.fixture(scope="session")
def zhou():
    return load_vehicle(config_path("vehicles/slocum_zhou.yaml"))


@pytest.fixture(scope="session")
def tsukuyomi():
    return load_vehicle(config_path("vehicles/tsukuyomi.yaml"))
