"""Pictures of the gas (SPEC §9): views, splatter and pointlike renders,
8-bit images and palettes applied afterwards."""

from protodisk.render.deposit import pointlike, select, splat, splatter, velocity_arrows
from protodisk.render.image import Image
from protodisk.render.movie import movie, snapshot_files
from protodisk.render.palettes import palette, wrbb
from protodisk.render.view import View

__all__ = [
    "Image",
    "View",
    "movie",
    "palette",
    "pointlike",
    "select",
    "snapshot_files",
    "splat",
    "splatter",
    "velocity_arrows",
    "wrbb",
]
