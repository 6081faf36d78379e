"""The golden hashes: the bits of two small runs (isothermal, and adiabatic
with β cooling) after a few base steps. A change to these bits is made on
purpose, in a commit that says why, with the new hashes; any other change
(a refactor, a speed-up, a new compiler path) must leave them as they are."""

import hashlib

import numpy as np
import pytest

from protodisk import Simulation
from protodisk.config import SimulationConfig
from protodisk.ic.disk import disk
from protodisk.ic.models import Disk, Planet, Star

#: SHA-256 (first 16 hex digits) of each run's final state, by case.
GOLDEN = {
    "isothermal": "9760597aa958fc41",
    "adiabatic-beta": "253341e1936e6e16",
}

PHYSICS = {
    "isothermal": {},
    "adiabatic-beta": {"eos": "adiabatic", "cooling": "beta", "cooling_beta": 5.0},
}


def state_digest(sim: Simulation) -> str:
    """A hash of every array of the state, gas ordered by id."""
    state = sim.state()
    digest = hashlib.sha256()
    order = np.argsort(state["gas"]["id"], kind="stable")
    for family, arrays in sorted(state.items()):
        for name in sorted(arrays):
            values = arrays[name][order] if family == "gas" else arrays[name]
            digest.update(f"{family}/{name}".encode())
            digest.update(np.ascontiguousarray(values).tobytes())
    digest.update(np.float64(sim.time_years).tobytes())
    return digest.hexdigest()[:16]


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("case", sorted(GOLDEN))
def test_the_bits_of_a_small_run_are_the_golden_ones(tmp_path, case, threads):
    snap = disk(Star(), Disk(), [Planet()], n_particles=2000, seed=7)
    config = SimulationConfig.model_validate(
        {
            "physics": PHYSICS[case],
            "numerics": {"base_step_years": 0.25},
            "output": {"run_dir": str(tmp_path / case)},
        }
    )
    sim = Simulation(snap, config, threads=threads)
    sim.run(t_end_years=0.75, progress=False)
    assert state_digest(sim) == GOLDEN[case]
