"""Exchange formats: tipsy (Gasoline, ChaNGa, pynbody)."""

from protodisk.io.tipsy import TipsyError, read_tipsy, write_tipsy

__all__ = ["TipsyError", "read_tipsy", "write_tipsy"]
