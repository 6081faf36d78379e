"""Which criterion of SPEC §6 set each rung: the engine's histogram per rung."""

import numpy as np

from protodisk import Simulation, ic
from protodisk.config import SimulationConfig
from protodisk.simulation import TIMESTEP_CRITERIA


def criteria_after_a_base_step(**numerics):
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=1500, seed=2)
    sim = Simulation(snap, SimulationConfig.model_validate({"numerics": numerics}))
    d = sim.step()
    counts = np.array([d.rung_criteria[c] for c in TIMESTEP_CRITERIA])
    return counts, d


def test_every_update_is_one_rung_assignment_with_one_criterion():
    counts, d = criteria_after_a_base_step()
    assert counts.sum() == d.profile["updates"]
    # The standard disk is acceleration-limited at SPEC §6's η (Courant seldom binds).
    acceleration = counts[TIMESTEP_CRITERIA.index("acceleration")].sum()
    assert acceleration > 0.9 * counts.sum()
    # The star follows the planet, one assignment per sub-step of the star.
    assert counts[TIMESTEP_CRITERIA.index("planets")].sum() > 0


def test_without_the_acceleration_limit_the_courant_condition_sets_the_rungs():
    counts, d = criteria_after_a_base_step(eta_accel=1e6)
    assert counts[TIMESTEP_CRITERIA.index("acceleration")].sum() == 0
    courant = counts[TIMESTEP_CRITERIA.index("courant")]
    assert courant.sum() > 0.5 * counts.sum()
    # Far fewer updates: the Courant steps are longer than the acceleration steps.
    reference, d_reference = criteria_after_a_base_step()
    assert d.profile["updates"] < d_reference.profile["updates"]
