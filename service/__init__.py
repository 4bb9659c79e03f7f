"""costrasterkit: cost rasters in memory, answered over HTTP."""

__version__ = "0.1.0"
