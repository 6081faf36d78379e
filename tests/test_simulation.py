"""Simulation: runs, snapshots, checkpoints, exact restarts, Ctrl-C, bad input."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest
from pydantic import ValidationError

from protodisk import Run, Simulation, Snapshot, units
from protodisk.config import SimulationConfig
from protodisk.errors import NumericalError, RunDirectoryError
from protodisk.ic.disk import disk
from protodisk.ic.models import Disk, Planet, Star

#: A base step of 0.25 yr keeps each step of a 1500-particle disk well under a second.
NUMERICS = {"base_step_years": 0.25}


def tiny_disk(n=1500, seed=2):
    return disk(Star(), Disk(), [Planet()], n_particles=n, seed=seed)


def config(run_dir, **sections):
    return SimulationConfig.model_validate(
        {"numerics": NUMERICS, "output": {"run_dir": str(run_dir), "snapshot_every_years": 0.25}}
        | sections
    )


def checkpoint_arrays(run_dir):
    with h5py.File(run_dir / "checkpoints" / "checkpoint.h5", "r") as f:
        return {
            f"{family}/{name}": data[()]
            for family in ("gas", "bodies")
            for name, data in f[family].items()
        }


def assert_same_bits(a, b):
    assert a.keys() == b.keys()
    for name in a:
        assert a[name].dtype == b[name].dtype and a[name].shape == b[name].shape, name
        assert np.array_equal(a[name], b[name]), f"{name} differs"


def test_run_writes_snapshots_checkpoint_and_diagnostics(tmp_path):
    sim = Run.start(tiny_disk(), config(tmp_path / "run"))
    summary = sim.run(t_end_years=0.5, progress=False)
    assert summary.base_steps == 2 and not summary.interrupted
    assert summary.time_years == pytest.approx(0.5)
    snapshots = sorted((tmp_path / "run" / "snapshots").glob("snapshot_*.h5"))
    assert [s.name for s in snapshots] == [f"snapshot_{k:05d}.h5" for k in range(3)]
    last = Snapshot.load(snapshots[-1])
    assert last.time_years == pytest.approx(0.5)
    assert np.array_equal(last.gas["id"], np.arange(1500))
    assert np.all(last.gas["rho"] > 0) and np.all(last.gas["h"] > 0)
    table = sim.diagnostics()
    assert len(table) == 2
    # Momentum and angular momentum of the whole system are conserved closely.
    l_z = table["angular_momentum_z"].to_numpy()
    assert abs(l_z[-1] / l_z[0] - 1) < 1e-4
    p = np.linalg.norm(table[["momentum_x", "momentum_y", "momentum_z"]].to_numpy(), axis=1)
    assert np.all(p < 1e-6 * l_z[0])
    counts = table[[c for c in table.columns if c.startswith("n_rung_")]].sum(axis=1)
    assert np.all(counts == 1500 + 2)


def test_resumed_run_is_bit_for_bit_the_uninterrupted_one(tmp_path):
    straight = Run.start(tiny_disk(), config(tmp_path / "a"))
    straight.run(t_end_years=0.5, progress=False)
    first = Run.start(tiny_disk(), config(tmp_path / "b"))
    first.run(t_end_years=0.25, progress=False)
    del first
    resumed = Run.resume(tmp_path / "b")
    assert resumed.time_years == pytest.approx(0.25)
    resumed.run(t_end_years=0.5, progress=False)
    assert_same_bits(checkpoint_arrays(tmp_path / "a"), checkpoint_arrays(tmp_path / "b"))
    a, b = (Snapshot.load(tmp_path / r / "snapshots" / "snapshot_00002.h5") for r in "ab")
    for family in ("gas", "star", "planets"):
        for name in getattr(a, family):
            assert np.array_equal(getattr(a, family)[name], getattr(b, family)[name])
    assert len(resumed.diagnostics()) == 2


def test_one_and_two_threads_give_identical_bits(tmp_path):
    for threads in (1, 2):
        sim = Run.start(tiny_disk(), config(tmp_path / f"t{threads}"), threads=threads)
        sim.run(t_end_years=0.5, progress=False)
    assert_same_bits(checkpoint_arrays(tmp_path / "t1"), checkpoint_arrays(tmp_path / "t2"))


SIGINT_SCRIPT = textwrap.dedent(
    """
    import sys
    from protodisk import Run
    from protodisk.config import SimulationConfig
    from protodisk.ic.disk import disk
    from protodisk.ic.models import Disk, Planet, Star
    snap = disk(Star(), Disk(), [Planet()], n_particles=1500, seed=2)
    base_step_years = float(sys.argv[3])
    config = SimulationConfig.model_validate(
        {"numerics": {"base_step_years": base_step_years},
         "output": {"run_dir": sys.argv[1], "snapshot_every_years": base_step_years}})
    simulation = Run.start(snap, config)
    print("ready", flush=True)
    summary = simulation.run(t_end_years=float(sys.argv[2]), progress=False)
    print("interrupted" if summary.interrupted else "finished", summary.base_steps, flush=True)
    """
)


def test_ctrl_c_checkpoints_and_the_resumed_run_is_bit_for_bit(tmp_path):
    straight = Run.start(tiny_disk(), config(tmp_path / "a"))
    straight.run(t_end_years=1.5, progress=False)
    script = tmp_path / "run.py"
    script.write_text(SIGINT_SCRIPT)
    run_dir = tmp_path / "b"
    child = subprocess.Popen(
        [sys.executable, str(script), str(run_dir), "1.5", "0.25"],
        stdout=subprocess.PIPE,
        text=True,
    )
    # Interrupt once the first base step is done, in the middle of a later one.
    deadline = time.monotonic() + 120
    while not (run_dir / "snapshots" / "snapshot_00001.h5").exists():
        assert time.monotonic() < deadline and child.poll() is None
        time.sleep(0.02)
    time.sleep(0.1)
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=120)
    assert child.returncode == 0
    ready, word, steps = out.split()
    assert word == "interrupted" and 1 <= int(steps) < 6
    Run.resume(run_dir).run(t_end_years=1.5, progress=False)
    assert_same_bits(checkpoint_arrays(tmp_path / "a"), checkpoint_arrays(run_dir))


def test_ctrl_c_leaves_a_long_base_step_at_once(tmp_path):
    # One base step of 40 yr takes about 13 s here: a Ctrl-C a second into it
    # must not wait for its end, and the checkpoint then holds its start.
    script = tmp_path / "run.py"
    script.write_text(SIGINT_SCRIPT)
    run_dir = tmp_path / "long"
    child = subprocess.Popen(
        [sys.executable, str(script), str(run_dir), "40", "40"], stdout=subprocess.PIPE, text=True
    )
    assert child.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=120)
    assert child.returncode == 0
    assert out.split() == ["interrupted", "0"]
    resumed = Run.resume(run_dir)
    assert resumed.time_years == 0.0 and resumed.base_steps == 0


def test_the_engine_reports_how_far_a_base_step_has_got(tmp_path):
    # A base step of 2 yr takes about half a second here: the engine is
    # asked how far it has got every 50 ms, for the progress line.
    numerics = {"base_step_years": 2.0}
    output = {"run_dir": str(tmp_path), "snapshot_every_years": 2.0}
    sim = Simulation(tiny_disk(), config(tmp_path, numerics=numerics, output=output))
    fractions = []
    diagnostics = sim.step(None, fractions.append)
    assert diagnostics is not None and sim.base_steps == 1
    assert fractions and all(0.0 <= f < 1.0 for f in fractions)
    assert fractions == sorted(fractions)


def test_a_run_directory_holding_a_run_is_refused_unless_overwritten(tmp_path):
    Run.start(tiny_disk(), config(tmp_path / "run"))
    with pytest.raises(RunDirectoryError, match="already holds a run"):
        Run.start(tiny_disk(seed=5), config(tmp_path / "run"))
    again = Run.start(tiny_disk(seed=5), config(tmp_path / "run"), overwrite=True)
    assert again.time_years == 0.0
    with pytest.raises(RunDirectoryError, match="no run to resume"):
        Run.resume(tmp_path / "nothing")


@pytest.mark.parametrize(
    ("sections", "field"),
    [
        ({"numerics": {"theta": 0.0}}, "numerics.theta"),
        ({"numerics": {"eta_accel": -0.1}}, "numerics.eta_accel"),
        ({"numerics": {"base_step_years": -1.0}}, "numerics.base_step_years"),
        ({"numerics": {"thetta": 0.5}}, "numerics.thetta"),
        ({"physics": {"alpha": "strong"}}, "physics.alpha"),
        ({"output": {"snapshot_every_years": 0}}, "output.snapshot_every_years"),
        ({"physics": {"eos": "adiabatic-capped"}}, "temperature_max_k"),
    ],
)
def test_bad_configuration_fails_before_the_run_naming_the_field(tmp_path, sections, field):
    with pytest.raises(ValidationError) as error:
        SimulationConfig.model_validate(sections)
    assert field.split(".")[-1] in str(error.value)
    assert not (tmp_path / "run").exists()


def test_negative_end_time_is_refused(tmp_path):
    sim = Run.start(tiny_disk(), config(tmp_path / "run"))
    with pytest.raises(ValueError, match="t_end_years"):
        sim.run(t_end_years=-1.0, progress=False)


def test_particles_going_non_finite_stop_the_run_and_keep_the_checkpoint(tmp_path):
    snap = tiny_disk()
    # Finite at the start, overflowing after a few kicks.
    snap.gas["vel"][17] = [1e100, 0.0, 0.0]
    sim = Run.start(snap, config(tmp_path / "run"))
    before = checkpoint_arrays(tmp_path / "run")
    with pytest.raises(NumericalError, match=r"became non-finite .* AU.*last good checkpoint"):
        sim.run(t_end_years=0.5, progress=False)
    assert_same_bits(before, checkpoint_arrays(tmp_path / "run"))


def test_two_d_mode_keeps_everything_in_the_plane(tmp_path):
    sim = Run.start(tiny_disk(), config(tmp_path / "run", physics={"two_d": True}))
    sim.run(t_end_years=0.25, progress=False)
    snap = sim.snapshot()
    for family in ("gas", "star", "planets"):
        assert np.all(getattr(snap, family)["pos"][:, 2] == 0.0)
        assert np.all(getattr(snap, family)["vel"][:, 2] == 0.0)


def test_time_is_reported_in_years(tmp_path):
    sim = Run.start(tiny_disk(), config(tmp_path / "run"))
    sim.run(t_end_years=0.3, progress=False)
    # Whole base steps: 0.3 yr needs two of 0.25 yr.
    assert sim.time_years == pytest.approx(0.5)
    assert sim.snapshot().time == pytest.approx(units.years_to_code(0.5))
    assert os.path.exists(tmp_path / "run" / "run.json")
