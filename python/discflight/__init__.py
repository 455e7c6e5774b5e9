"""discflight: spinning-disc flight simulation, tracking and coefficient fits.

The functions call the same library code as the command-line tools (discsim, disctrack,
discfit), so the numbers are the tools' numbers. Keyword names are the tools' long option
names with underscores (``--phi-deg`` -> ``phi_deg``). Bad input raises ValueError with the
tool's message; other failures raise RuntimeError. Ctrl-C stops a long sweep or fit.
"""
from ._discflight import (__version__, fit, fly, read_track, sweep, track,  # noqa: F401
                          write_track)

__all__ = ["fly", "sweep", "fit", "track", "read_track", "write_track", "__version__"]
