"""Shared fixtures: the standard disk of the gravity tests."""

import pytest

from protodisk.gravity import standard_disk_point_masses


@pytest.fixture(scope="session")
def disk_10k():
    return standard_disk_point_masses(10_000, seed=3)
