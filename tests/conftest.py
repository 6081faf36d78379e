"""Shared fixtures: the standard disk of the gravity tests."""

import numpy as np
import pytest

from protodisk.demo import standard_disk


@pytest.fixture(scope="session")
def disk_10k():
    return standard_disk(10_000, seed=3)


def relative_errors(acc: np.ndarray, reference: np.ndarray) -> np.ndarray:
    return np.linalg.norm(acc - reference, axis=1) / np.linalg.norm(reference, axis=1)
