"""Movies of a run: one rendered frame per snapshot, rendered in parallel."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from protodisk.render.deposit import splatter
from protodisk.render.image import Image
from protodisk.render.view import View
from protodisk.snapshot import Snapshot

ViewChoice = Callable[[Snapshot], View]


def snapshot_files(source: str | Path) -> list[Path]:
    """The snapshot files of a run directory (its snapshots/ folder or itself), in order."""
    source = Path(source)
    if source.is_file():
        return [source]
    folder = source / "snapshots" if (source / "snapshots").is_dir() else source
    files = sorted(folder.glob("*.h5"))
    if not files:
        raise FileNotFoundError(f"{source}: no snapshot files (*.h5) found")
    return files


def movie(
    snapshots: Sequence[str | Path],
    output: str | Path,
    view: ViewChoice = lambda snap: View.face_on(60.0, 512),
    quantity: str = "surface_density",
    palette: str = "wrbb",
    fps: float = 10.0,
    workers: int = 2,
    progress: bool = True,
) -> int:
    """Writes an MP4 (or a GIF, by the output's suffix) of the gas with one
    frame per snapshot; the colour limits of the first frame hold for all.

    ``view`` picks each frame's view from its snapshot (e.g. following a
    planet: ``lambda s: View.follow_planet(s, 0, 4.0, 512)``). Returns the
    number of frames.
    """
    import imageio.v2 as imageio
    from rich.progress import Progress

    paths = [Path(p) for p in snapshots]
    if not paths:
        raise ValueError("snapshots: no snapshot to make a movie of")
    first = splatter(Snapshot.load(paths[0]), view(Snapshot.load(paths[0])), quantity)
    limits = first.limits

    def frame(path: Path) -> np.ndarray:
        snap = Snapshot.load(path)
        image: Image = splatter(snap, view(snap), quantity, limits=limits, threads=1)
        return (image.rgb(palette) * 255).astype(np.uint8)

    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    with Progress(disable=not progress) as bar, ThreadPoolExecutor(workers) as pool:
        task = bar.add_task(f"Rendering {len(paths)} frames", total=len(paths))
        frames = []
        for rgb in pool.map(frame, paths):
            frames.append(rgb)
            bar.advance(task)
    if output.suffix.lower() == ".gif":
        imageio.mimsave(output, frames, duration=1000.0 / fps, loop=0)
    else:
        with imageio.get_writer(output, fps=fps, macro_block_size=1) as writer:
            for rgb in frames:
                writer.append_data(rgb)
    return len(frames)
