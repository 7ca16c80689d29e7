"""Writing files so that no reader ever sees half of one."""

from __future__ import annotations

import os
from pathlib import Path


def atomic_write(path: Path, data: bytes, *, durable: bool = False) -> None:
    """Write through a temporary file in the same folder, renamed into place.

    With ``durable`` the data are fsynced before the rename (survives power loss, costs
    milliseconds); ROS's map_saver does not, and neither do we by default. The store, which must
    survive a crash, writes its blobs durably.
    """
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with tmp.open("wb") as f:
            f.write(data)
            if durable:
                f.flush()
                os.fsync(f.fileno())
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
