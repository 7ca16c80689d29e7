"""mapyard: robot-specific 2D maps from shared 3D OctoMaps, and warehouse floor surveys."""

__version__ = "0.1.0"
