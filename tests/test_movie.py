"""Movies and the render command: one frame per snapshot, readable back."""

import os
import re
import stat

import numpy as np
import pytest
from test_cli_init import protodisk

from protodisk import ic, render
from protodisk.errors import UsageError
from protodisk.io import write_tipsy

imageio = pytest.importorskip("imageio.v2")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    (folder / "snapshots").mkdir()
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=3000, seed=1)
    for k in range(5):
        angle = 0.3 * k
        rotation = np.array(
            [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
        )
        for family in (snap.gas, snap.star, snap.planets):
            family["pos"] = family["pos"] @ rotation.T
        snap.time = 16.0 * k
        snap.save(folder / "snapshots" / f"snapshot_{k:04d}.h5")
    return folder


def test_movie_has_one_frame_per_snapshot(run_dir, tmp_path):
    files = render.snapshot_files(run_dir)
    assert len(files) == 5
    frames = render.movie(files, tmp_path / "disk.mp4", progress=False)
    assert frames == 5
    reader = imageio.get_reader(tmp_path / "disk.mp4")
    assert reader.count_frames() == 5
    assert reader.get_data(0).shape == (512, 512, 3)
    # Co-rotating with the planet, the rigidly turned disk looks the same in every frame.
    follow = render.movie(
        files,
        tmp_path / "planet.mp4",
        view=lambda s: render.View.follow_planet(s, 0, 6.0, 64),
        progress=False,
    )
    planet = imageio.get_reader(tmp_path / "planet.mp4")
    assert follow == 5 and planet.count_frames() == 5
    assert np.abs(planet.get_data(0).astype(int) - planet.get_data(4)).mean() < 3
    gif = render.movie(
        files, tmp_path / "disk.gif", view=lambda s: render.View.face_on(60, 64), progress=False
    )
    assert gif == 5 and len(imageio.mimread(tmp_path / "disk.gif")) == 5


def test_render_and_movie_commands(run_dir, tmp_path):
    out = protodisk(
        "render",
        str(run_dir / "snapshots" / "snapshot_0002.h5"),
        "-o",
        "d.png",
        "--colorbar",
        "--scale-bar",
        "--markers",
        "--minus-keplerian",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "d.png").stat().st_size > 0
    from protodisk.snapshot import Snapshot

    write_tipsy(Snapshot.load(run_dir / "snapshots" / "snapshot_0000.h5"), tmp_path / "s.tipsy")
    out = protodisk(
        "render", "s.tipsy", "-o", "t.png", "--view", "edge-on", "--pixels", "100", cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    out = protodisk("movie", str(run_dir), "-o", "m.mp4", "--quiet", "--pixels", "64", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert imageio.get_reader(tmp_path / "m.mp4").count_frames() == 5
    out = protodisk("movie", str(tmp_path / "nowhere"), "-o", "x.mp4", cwd=tmp_path)
    assert out.returncode == 2 and "no snapshot files" in out.stderr


@pytest.mark.parametrize(
    ("output", "fps", "message"),
    [
        ("m.mp4", 0.0, "fps: 0.0 frames per second; expected a finite number > 0"),
        ("m.mp4", -2.0, "fps: -2.0 frames per second"),
        ("m.gif", float("nan"), "fps: nan frames per second"),
        ("m.mp4", float("inf"), "fps: inf frames per second"),
        ("m.avi", 10.0, "m.avi' has extension '.avi'; expected one of .mp4, .gif"),
    ],
)
def test_bad_movie_options_are_refused_before_any_snapshot_is_read(tmp_path, output, fps, message):
    garbage = tmp_path / "snapshot_0000.h5"
    garbage.write_bytes(b"not HDF5")  # reading it first would be a different error
    with pytest.raises(UsageError, match=re.escape(message)):
        render.movie([garbage], tmp_path / output, fps=fps, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["snapshot_0000.h5"]


def test_movies_are_written_whole_with_the_umask_permissions(run_dir, tmp_path):
    previous = os.umask(0o022)
    try:
        for name in ("m.mp4", "m.gif"):
            render.movie(
                render.snapshot_files(run_dir)[:2],
                tmp_path / name,
                view=lambda s: render.View.face_on(60, 32),
                fps=4.0,
                progress=False,
            )
    finally:
        os.umask(previous)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.gif", "m.mp4"]
    assert {stat.S_IMODE((tmp_path / n).stat().st_mode) for n in ("m.gif", "m.mp4")} == {0o644}
    reader = imageio.get_reader(tmp_path / "m.mp4")
    assert reader.count_frames() == 2 and reader.get_meta_data()["fps"] == 4.0
