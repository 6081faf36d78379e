"""The tree of the code behind the thesis (SPEC §3), for its accuracy only.

A binary tree (the longest side split at its midpoint, boxes shrunk to fit,
buckets of 8), moments about each cell's centre of mass to hexadecapole
order, and a cell opened when the sphere of radius
r_open = max(B_max, (2/√3) B_max/θ) about its centre of mass touches the
target bucket's box; cells of fewer than 4 particles always opened. The
SPEC leaves the softening of cells open: here a cell is also opened when one
of its pairs with the bucket could lie within the softening reach 2ε_ab,
which can only make this reference more accurate.

Speed is not the point: each particle of an accepted cell is expanded about
the cell's centre of mass one by one (the Legendre series of 1/r and the
Gegenbauer series of its gradient to fourth order in the offset, which is
what the cell's moments to hexadecapole order sum to), and only the
difference from the exact Newtonian pair is returned, to be added to direct
summation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

BUCKET_SIZE = 8
MIN_CELL_PARTICLES = 4


@dataclass
class Cell:
    """A node of the tree: its particles `order[start:end]`, its box (AU),
    centre of mass (AU), B_max (AU) and largest softening (AU)."""

    start: int
    end: int
    lo: np.ndarray
    hi: np.ndarray
    centre: np.ndarray
    b_max: float
    softening_max: float
    children: list[int] = field(default_factory=list)


def build(
    pos: np.ndarray, mass: np.ndarray, softening: np.ndarray
) -> tuple[list[Cell], np.ndarray]:
    """The cells (the root first) and the particle order they index."""
    order = np.arange(len(mass))
    cells: list[Cell] = []

    def add(start: int, end: int) -> int:
        members = order[start:end]
        x, m = pos[members], mass[members]
        centre = (m[:, None] * x).sum(axis=0) / m.sum()
        cell = Cell(
            start,
            end,
            x.min(axis=0),
            x.max(axis=0),
            centre,
            float(np.sqrt(((x - centre) ** 2).sum(axis=1).max())),
            float(softening[members].max()),
        )
        cells.append(cell)
        index = len(cells) - 1
        axis = int(np.argmax(cell.hi - cell.lo))
        middle = 0.5 * (cell.lo[axis] + cell.hi[axis])
        below = x[:, axis] < middle
        if end - start > BUCKET_SIZE and 0 < below.sum() < end - start:
            order[start:end] = np.concatenate([members[below], members[~below]])
            split = start + int(below.sum())
            cell.children = [add(start, split), add(split, end)]
        return index

    add(0, len(mass))
    return cells, order


def _box_distance(point: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - point, point - hi))))


def accepted_cells(cells: list[Cell], bucket: Cell, theta: float) -> list[Cell]:
    """The cells that act on `bucket` through their expansions."""
    accepted, stack = [], [cells[0]]
    while stack:
        cell = stack.pop()
        r_open = max(cell.b_max, 2.0 / np.sqrt(3.0) * cell.b_max / theta)
        softening_reach = cell.b_max + (cell.softening_max + bucket.softening_max)
        distance = _box_distance(cell.centre, bucket.lo, bucket.hi)
        if cell.end - cell.start >= MIN_CELL_PARTICLES and distance >= max(r_open, softening_reach):
            accepted.append(cell)
        else:
            stack.extend(cells[c] for c in cell.children)
    return accepted


def _expansion_error(
    targets: np.ndarray, sources: np.ndarray, mass: np.ndarray, centres: np.ndarray
) -> np.ndarray:
    """Σ over sources of (the fourth-order expansion about its centre − the
    exact Newtonian pull) on each target (G = 1)."""
    relative = targets[:, None, :] - centres[None, :, :]
    offset = (sources - centres)[None, :, :]
    r = np.linalg.norm(relative, axis=2)
    s = np.linalg.norm(offset, axis=2) / r
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.nan_to_num((relative * offset).sum(axis=2) / (r * np.linalg.norm(offset, axis=2)))
    gegenbauer = [
        np.ones_like(t),
        3.0 * t,
        (15.0 * t**2 - 3.0) / 2.0,
        (35.0 * t**3 - 15.0 * t) / 2.0,
        (315.0 * t**4 - 210.0 * t**2 + 15.0) / 8.0,
    ]
    along_offset = sum(c * s**n for n, c in enumerate(gegenbauer[:4]))
    along_relative = sum(c * s**n for n, c in enumerate(gegenbauer))
    r3 = r[:, :, None] ** 3
    expanded = (offset * along_offset[:, :, None] - relative * along_relative[:, :, None]) / r3
    separation = offset - relative
    exact = separation / np.linalg.norm(separation, axis=2)[:, :, None] ** 3
    return ((expanded - exact) * mass[None, :, None]).sum(axis=1)


def accelerations(
    pos: np.ndarray,
    mass: np.ndarray,
    softening: np.ndarray,
    theta: float,
    direct: np.ndarray,
    sample: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The reference tree's accelerations (AU per code time², G = 1) of the
    particles of `sample` of its buckets (drawn with seed 0; all when None),
    from `direct`, the accelerations by direct summation; and those
    particles."""
    cells, order = build(pos, mass, softening)
    leaves = [cell for cell in cells if not cell.children]
    chosen = (
        range(len(leaves))
        if sample is None
        else np.random.default_rng(0).choice(
            len(leaves), size=min(sample, len(leaves)), replace=False
        )
    )
    targets_all, acc_all = [], []
    for k in chosen:
        bucket = leaves[k]
        targets = order[bucket.start : bucket.end]
        accepted = accepted_cells(cells, bucket, theta)
        members = [order[c.start : c.end] for c in accepted]
        sources = np.concatenate(members) if members else np.zeros(0, dtype=int)
        centres = np.repeat(
            np.array([c.centre for c in accepted]).reshape(-1, 3), [len(m) for m in members], axis=0
        )
        error = _expansion_error(pos[targets], pos[sources], mass[sources], centres)
        targets_all.append(targets)
        acc_all.append(direct[targets] + error)
    return np.concatenate(acc_all), np.concatenate(targets_all)
