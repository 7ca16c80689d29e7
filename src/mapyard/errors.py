"""The exceptions mapyard raises. Front ends translate them into exit codes and HTTP statuses.

Every exception derives from :class:`MapyardError`; errors caused by bad input also derive from
:class:`ValueError`, so callers that only know the standard library still catch them.
"""

from __future__ import annotations


class MapyardError(Exception):
    """Root of every error mapyard raises on purpose."""


class MapFormatError(MapyardError, ValueError):
    """A map file (OctoMap, map_server PGM/YAML, point cloud, scan graph) is malformed."""

    def __init__(self, message: str, *, path: str | None = None, offset: int | None = None) -> None:
        where = []
        if path is not None:
            where.append(str(path))
        if offset is not None:
            where.append(f"byte {offset}")
        self.path = path
        self.offset = offset
        self.reason = message
        super().__init__(f"{': '.join(where)}: {message}" if where else message)


class RobotModelError(MapyardError, ValueError):
    """A robot description (URDF, xacro, SRDL) is malformed or inconsistent."""


class ExtractionError(MapyardError, ValueError):
    """Parameters for 3D-to-2D map extraction are impossible (empty band, NaN height, ...)."""


class ParameterError(MapyardError, ValueError):
    """A parameter is out of its valid range."""


class LogFormatError(MapyardError, ValueError):
    """A sensor log (ROS bag, MCAP, CARMEN, rover log) is malformed, truncated or unsupported."""
