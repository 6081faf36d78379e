"""The viewer's server: a Starlette app over one run directory.

Routes: ``/`` the page; ``/static/…`` its script and style (from the
package, never from the run directory); ``/api/snapshots`` the snapshots
with their times and the star's and planets' positions; ``/api/palettes``
the palettes as 256 RGB triples; ``/api/render`` one view of one snapshot as
8-bit values (row 0 at the top), its limits in headers. Renders run in a
thread pool and are cached; a request older than the same client's newest
is answered 409 without rendering.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from functools import lru_cache
from pathlib import Path
from urllib.parse import quote

import numpy as np
from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from protodisk.render import View, splatter
from protodisk.render.image import SCALES
from protodisk.render.movie import snapshot_files
from protodisk.render.palettes import palette
from protodisk.snapshot import Snapshot

STATIC = Path(__file__).resolve().parent / "static"
#: Palettes offered by the page.
PALETTES = ("wrbb", "inferno", "viridis", "magma", "gray")
#: Largest image side served, in pixels.
MAX_PIXELS = 2048
#: Rendered frames kept.
FRAME_CACHE = 64


class RequestError(ValueError):
    """A request the server refuses; the message says which parameter and why."""


def _vector(request: Request, name: str, default: tuple[float, float, float]) -> np.ndarray:
    text = request.query_params.get(name)
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise RequestError(f"{name}: {text!r} is not three numbers separated by commas") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise RequestError(f"{name}: {text!r} is not three finite numbers")
    return np.array(values)


def _number(request: Request, name: str, default: float, low: float, high: float) -> float:
    text = request.query_params.get(name)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        raise RequestError(f"{name}: {text!r} is not a number") from None
    if not (math.isfinite(value) and low <= value <= high):
        raise RequestError(f"{name}: {value} is outside {low}..{high}")
    return value


class Viewer:
    """The state of the server: the run's snapshots, caches, the newest request per client."""

    def __init__(self, run_dir: str | Path) -> None:
        self.run_dir = Path(run_dir).resolve()
        self.files = snapshot_files(self.run_dir)
        self.frames: OrderedDict[tuple, tuple[bytes, dict]] = OrderedDict()
        self.newest: dict[str, int] = {}
        self.lock = threading.Lock()
        self.load = lru_cache(maxsize=4)(self._load)
        self.members = lru_cache(maxsize=16)(self._members)

    def _load(self, index: int) -> Snapshot:
        return Snapshot.load(self.files[index])

    def _members(self, index: int, planet: int) -> np.ndarray:
        from protodisk.analysis import captured_envelope

        return captured_envelope(self.load(index), planet).member_ids

    def snapshot_index(self, request: Request) -> int:
        text = request.query_params.get("snapshot", "0")
        if not text.isdigit() or int(text) >= len(self.files):
            raise LookupError(f"snapshot: {text!r} is not one of 0..{len(self.files) - 1}")
        return int(text)

    def listing(self) -> list[dict]:
        """Per snapshot: time, counts, the star's and planets' positions, the gas arrays
        (read from the files' headers and small datasets, not the whole snapshots)."""
        import h5py

        from protodisk.snapshot import PART_TYPES

        rows = []
        for k, path in enumerate(self.files):
            with h5py.File(path, "r") as f:
                gas, star, planets = (f[PART_TYPES[name]] for name in ("gas", "star", "planets"))
                arrays = sorted(str(d.attrs["protodisk_name"]) for d in gas.values() if d.ndim == 1)
                has_star = len(star["ParticleIDs"]) > 0
                rows.append(
                    {
                        "index": k,
                        "file": path.name,
                        "time_years": float(f["Header"].attrs["TimeYears"]),
                        "gas": int(gas["ParticleIDs"].shape[0]),
                        "star": star["Coordinates"][0].tolist() if has_star else None,
                        "planets": planets["Coordinates"][()].tolist(),
                        "arrays": [a for a in arrays if a != "id"],
                    }
                )
        return rows

    def render(self, request: Request) -> tuple[bytes, dict]:
        index = self.snapshot_index(request)
        pixels = int(_number(request, "pixels", 512, 1, MAX_PIXELS))
        width = _number(request, "width", 60.0, 1e-6, 1e6)
        center = _vector(request, "center", (0.0, 0.0, 0.0))
        look = _vector(request, "look", (0.0, 0.0, -1.0))
        up = _vector(request, "up", (0.0, 1.0, 0.0))
        scale = request.query_params.get("scale", "log")
        if scale not in SCALES:
            raise RequestError(f"scale: {scale!r} is not one of {list(SCALES)}")
        snap = self.load(index)
        quantity = request.query_params.get("quantity", "surface_density")
        if quantity != "surface_density" and quantity not in snap.gas:
            raise RequestError(f"quantity: {quantity!r} is neither surface_density nor a gas array")
        selection = self._selection(request, index, snap)
        key = (index, pixels, width, *center, *look, *up, scale, quantity, repr(selection))
        with self.lock:
            if key in self.frames:
                self.frames.move_to_end(key)
                return self.frames[key]
        try:
            view = View(center=center, look_along=look, up=up, width_au=width, pixels=pixels)
        except ValueError as error:
            raise RequestError(str(error)) from None
        image = splatter(snap, view, quantity, selection=selection, scale=scale)
        low, high = image.limits
        headers = {
            "X-Low": repr(low),
            "X-High": repr(high),
            "X-Unit": quote(image.unit),
            "X-Time-Years": repr(snap.time_years),
        }
        frame = (image.values.tobytes(), headers)
        with self.lock:
            self.frames[key] = frame
            while len(self.frames) > FRAME_CACHE:
                self.frames.popitem(last=False)
        return frame

    def _selection(self, request: Request, index: int, snap: Snapshot) -> object:
        members = request.query_params.get("members")
        if members is not None:
            if not members.isdigit() or int(members) >= snap.count("planets"):
                raise RequestError(f"members: {members!r} is not a planet index")
            return self.members(index, int(members))
        text = request.query_params.get("select")
        if not text:
            return None
        parts = text.split(":")
        if len(parts) != 3 or parts[0] not in snap.gas:
            raise RequestError(f"select: {text!r} is not ARRAY:LOW:HIGH of a gas array")
        try:
            low, high = float(parts[1]), float(parts[2])
        except ValueError:
            raise RequestError(f"select: {text!r}: LOW and HIGH must be numbers") from None
        return {parts[0]: (low, high)}

    def is_stale(self, request: Request) -> bool:
        """Records the client's request number; True when a newer one was seen."""
        client, seq = request.query_params.get("client"), request.query_params.get("seq")
        if client is None or seq is None or not seq.isdigit():
            return False
        with self.lock:
            newest = max(self.newest.get(client, -1), int(seq))
            self.newest[client] = newest
        return int(seq) < newest


def create_app(run_dir: str | Path) -> Starlette:
    """The viewer app over one run directory (or folder of snapshots)."""
    viewer = Viewer(run_dir)

    async def page(request: Request) -> Response:
        return FileResponse(STATIC / "index.html")

    async def snapshots(request: Request) -> Response:
        return JSONResponse(await run_in_threadpool(viewer.listing))

    async def palettes(request: Request) -> Response:
        table = {
            name: np.round(palette(name, 256) * 255).astype(int).ravel().tolist()
            for name in PALETTES
        }
        return JSONResponse(table)

    async def render(request: Request) -> Response:
        if viewer.is_stale(request):
            return JSONResponse({"error": "a newer request replaced this one"}, status_code=409)
        try:
            body, headers = await run_in_threadpool(viewer.render, request)
        except LookupError as error:
            return JSONResponse({"error": str(error)}, status_code=404)
        except (RequestError, ValueError) as error:
            return JSONResponse({"error": str(error)}, status_code=400)
        return Response(body, media_type="application/octet-stream", headers=headers)

    routes = [
        Route("/", page),
        Route("/api/snapshots", snapshots),
        Route("/api/palettes", palettes),
        Route("/api/render", render),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    app = Starlette(routes=routes)
    app.state.viewer = viewer
    return app


def serve(
    run_dir: str | Path, host: str = "127.0.0.1", port: int = 8000, open_browser: bool = False
) -> None:
    """Serves the viewer until Ctrl-C; prints the address."""
    import uvicorn

    app = create_app(run_dir)
    url = f"http://{host}:{port}/"
    print(f"protodisk view: {Path(run_dir)} at {url} (Ctrl-C to stop)", flush=True)
    if open_browser:
        import webbrowser

        threading.Timer(1.0, webbrowser.open, args=(url,)).start()
    uvicorn.run(app, host=host, port=port, log_level="warning")
