"""Exchange formats: tipsy (Gasoline, ChaNGa, pynbody), which format a file name
means, and opening snapshots in yt (``yt_load``; yt is imported only when called)."""

from protodisk.io.formats import file_format
from protodisk.io.tipsy import TipsyError, read_tipsy, write_tipsy
from protodisk.io.yt import yt_load

__all__ = ["TipsyError", "file_format", "read_tipsy", "write_tipsy", "yt_load"]
