"""protodisk.gravity: accuracy against direct summation, exactness, determinism, errors."""

import os
import subprocess
import sys

import numpy as np
import pytest
import reference_tree

from protodisk import InvalidArgumentError, gravity
from protodisk.gravity import relative_errors


def test_tree_accuracy_on_the_disk(disk_10k):
    pos, mass, softening = disk_10k
    reference, reference_pot = gravity.accelerations(pos, mass, softening, method="direct")
    acc, pot = gravity.accelerations(pos, mass, softening, theta=0.7)
    errors = relative_errors(acc, reference)
    assert np.median(errors) <= 4e-4
    assert np.percentile(errors, 99) <= 4e-3
    assert np.percentile(np.abs(pot / reference_pot - 1.0), 99) < 1e-4
    coarse, _ = gravity.accelerations(pos, mass, softening, theta=1.0)
    assert np.median(relative_errors(coarse, reference)) > 2 * np.median(errors)


@pytest.mark.parametrize("theta", [0.5, 0.7])
def test_tree_matches_or_beats_the_reference_tree(disk_10k, theta):
    # SPEC §3: the errors of the thesis code's tree at the same θ, on the
    # particles of 200 of its buckets (1600 targets), bound ours there.
    pos, mass, softening = disk_10k
    direct, _ = gravity.accelerations(pos, mass, softening, method="direct")
    theirs, targets = reference_tree.accelerations(pos, mass, softening, theta, direct, 200)
    ours, _ = gravity.accelerations(pos, mass, softening, theta=theta)
    their_errors = relative_errors(theirs, direct[targets])
    our_errors = relative_errors(ours[targets], direct[targets])
    for quantile in (50, 99):
        assert np.percentile(our_errors, quantile) < np.percentile(their_errors, quantile)


def test_star_included_gives_tiny_errors(disk_10k):
    # The star is summed directly: the disk's own errors, a hundredth of the star's pull.
    pos, mass, softening = disk_10k
    pos = np.vstack([pos, [[0.0, 0.0, 0.0]]])
    mass = np.append(mass, 1.0)
    softening = np.append(softening, 0.4)
    reference, _ = gravity.accelerations(pos, mass, softening, method="direct")
    acc, _ = gravity.accelerations(pos, mass, softening)
    errors = relative_errors(acc, reference)
    assert np.median(errors) <= 5e-6
    assert np.percentile(errors, 99) <= 5e-5


def test_direct_summation_conserves_momentum(disk_10k):
    pos, mass, softening = (a[:3000] for a in disk_10k)
    acc, _ = gravity.accelerations(pos, mass, softening, method="direct")
    force = mass[:, None] * acc
    assert np.all(np.abs(force.sum(axis=0)) < 1e-13 * np.abs(force).sum(axis=0))


@pytest.mark.parametrize("separation", [0.1, 0.45, 2.0])
def test_two_particles_feel_the_analytic_softened_force(separation):
    eps = 0.25  # mutual softening of 0.2 and 0.3
    pos = np.array([[0.0, 0.0, 0.0], [separation, 0.0, 0.0]])
    acc, pot = gravity.accelerations(pos, [1.0, 2.0], [0.2, 0.3], method="direct")
    u = separation / eps
    if u < 1:
        f = 4 / 3 - 6 / 5 * u**2 + u**3 / 2
        g = 2 / 3 * u**2 - 3 / 10 * u**4 + u**5 / 10 - 7 / 5
    elif u < 2:
        f = 8 / 3 - 3 * u + 6 / 5 * u**2 - u**3 / 6 - 1 / (15 * u**3)
        g = 4 / 3 * u**2 - u**3 + 3 / 10 * u**4 - u**5 / 30 - 8 / 5 + 1 / (15 * u)
    else:
        f, g = 1 / u**3, -1 / u
    expected = 2.0 * separation / eps**3 * f
    assert acc[0, 0] == pytest.approx(expected, rel=1e-13)
    assert acc[1, 0] == pytest.approx(-expected / 2, rel=1e-13)
    assert pot[0] == pytest.approx(2.0 / eps * g, rel=1e-13)


def test_one_and_two_threads_give_identical_bits(disk_10k):
    pos, mass, softening = disk_10k
    for method in ("tree", "direct"):
        one = gravity.accelerations(pos, mass, softening, method=method, threads=1)
        two = gravity.accelerations(pos, mass, softening, method=method, threads=2)
        assert np.array_equal(one[0], two[0]) and np.array_equal(one[1], two[1])


def test_rayon_num_threads_is_honoured():
    code = "from protodisk import _engine; print(_engine.default_thread_count())"
    env = dict(os.environ, RAYON_NUM_THREADS="3")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "3", out.stderr


def _good():
    return np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]], np.ones(2), np.full(2, 0.1)


@pytest.mark.parametrize(
    ("change", "argument"),
    [
        (lambda p, m, s: (p[:, :2], m, s), "pos"),
        (lambda p, m, s: (p, m[:1], s), "mass"),
        (lambda p, m, s: (p, m, s[:1]), "softening"),
        (lambda p, m, s: (np.where(p == 1, np.nan, p), m, s), "pos"),
        (lambda p, m, s: (np.where(p == 1, np.inf, p), m, s), "pos"),
        (lambda p, m, s: (p, -m, s), "mass"),
        (lambda p, m, s: (p, m, -s), "softening"),
        (lambda p, m, s: (p, m, 0 * s), "softening"),
    ],
)
def test_bad_input_raises_value_error_naming_it(change, argument):
    pos, mass, softening = change(*_good())
    with pytest.raises(ValueError, match=f"^{argument}:"):
        gravity.accelerations(pos, mass, softening)


@pytest.mark.parametrize("theta", [0.0, -0.5, float("nan")])
def test_bad_theta_is_refused(theta):
    with pytest.raises(InvalidArgumentError, match="^theta:"):
        gravity.accelerations(*_good(), theta=theta)


def test_unknown_method_and_threads_are_refused():
    with pytest.raises(ValueError, match="^method:"):
        gravity.accelerations(*_good(), method="fmm")
    with pytest.raises(ValueError, match="^threads:"):
        gravity.accelerations(*_good(), threads=0)


def test_a_few_heavy_particles_are_summed_exactly():
    # Each of 60 equal masses holds more than 1 % of the total: no tree at all.
    pos = np.random.default_rng(5).normal(size=(60, 3))
    mass, softening = np.ones(60), np.full(60, 0.05)
    tree = gravity.accelerations(pos, mass, softening, theta=0.7)
    direct = gravity.accelerations(pos, mass, softening, method="direct")
    assert np.array_equal(tree[0], direct[0]) and np.array_equal(tree[1], direct[1])
