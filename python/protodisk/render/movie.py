"""Movies of a run: one rendered frame per snapshot, rendered in parallel."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from protodisk.atomic import atomic_path, write_bytes
from protodisk.errors import UsageError
from protodisk.render.deposit import splatter
from protodisk.render.image import Image
from protodisk.render.view import View
from protodisk.snapshot import Snapshot

ViewChoice = Callable[[Snapshot], View]
#: Movie containers by the output's extension.
MOVIE_FORMATS = {".mp4": "mp4", ".gif": "gif"}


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


def check_movie_options(
    output: str | Path, fps: float, names: tuple[str, str] = ("output", "fps")
) -> str:
    """The container of a movie file (``mp4`` or ``gif``, by its extension);
    UsageError for another extension or a frame rate that is not finite and
    > 0, naming the argument (``names``: of the output and of the rate)."""
    container = MOVIE_FORMATS.get(Path(output).suffix.lower())
    if container is None:
        raise UsageError(
            f"{names[0]}: {str(output)!r} has extension {Path(output).suffix or '(none)'!r}; "
            f"expected one of {', '.join(MOVIE_FORMATS)}"
        )
    if not (math.isfinite(fps) and fps > 0):
        raise UsageError(f"{names[1]}: {fps} frames per second; expected a finite number > 0")
    return container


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
    frame per snapshot, ``fps`` frames per second; the colour limits of the
    first frame hold for all. The file appears whole when every frame is
    rendered (atomically), or not at all.

    ``view`` picks each frame's view from its snapshot (e.g. following a
    planet: ``lambda s: View.follow_planet(s, 0, 4.0, 512)``). Returns the
    number of frames.
    """
    import imageio.v2 as imageio
    import imageio_ffmpeg
    from rich.progress import Progress

    container = check_movie_options(output, fps)
    paths = [Path(p) for p in snapshots]
    if not paths:
        raise UsageError("snapshots: no snapshot to make a movie of")
    first_snapshot = Snapshot.load(paths[0])
    limits = splatter(first_snapshot, view(first_snapshot), quantity).limits

    def frame(path: Path) -> np.ndarray:
        snap = Snapshot.load(path)
        image: Image = splatter(snap, view(snap), quantity, limits=limits, threads=1)
        return (image.rgb(palette) * 255).astype(np.uint8)

    with Progress(disable=not progress) as bar, ThreadPoolExecutor(workers) as pool:
        task = bar.add_task(f"Rendering {len(paths)} frames", total=len(paths))
        frames = []
        for rgb in pool.map(frame, paths):
            frames.append(rgb)
            bar.advance(task)
    if container == "gif":
        gif = imageio.mimwrite("<bytes>", frames, format="GIF", duration=1000.0 / fps, loop=0)
        write_bytes(output, gif)
        return len(frames)
    height, width = frames[0].shape[:2]
    with atomic_path(output) as temporary:
        writer = imageio_ffmpeg.write_frames(
            str(temporary),
            (width, height),
            fps=fps,
            macro_block_size=1,
            output_params=["-f", "mp4"],
        )
        try:
            writer.send(None)
            for rgb in frames:
                writer.send(np.ascontiguousarray(rgb))
        finally:
            writer.close()
    return len(frames)
