"""The browser viewer: a local server that renders 8-bit images of a run's
snapshots, and a static page that turns, zooms and plays them (palettes are
applied in the browser)."""

from protodisk.viewer.server import create_app, serve

__all__ = ["create_app", "serve"]
