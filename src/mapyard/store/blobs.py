"""Content-addressed blob store on the local disk.

A blob lives at ``<root>/<aa>/<bb>/<sha256>``; the two fan-out levels keep folders small. Writes go
to ``<root>/tmp/`` first, are fsynced, then renamed into place (and the folder fsynced), so a blob
either exists whole under its name or not at all. Temporary files left by a killed process are
removed by :meth:`BlobStore.clean_temporary` at startup.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass
from pathlib import Path

from mapyard.errors import ParameterError

SHA256 = re.compile(r"^[0-9a-f]{64}$")
CHUNK = 1 << 20


class BlobTooLarge(ParameterError):
    """An upload exceeded the configured size limit."""


@dataclass(frozen=True, slots=True)
class BlobInfo:
    """What the store knows about a blob: its sha256 (hex) and size in bytes."""

    sha256: str
    size: int


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class Staged:
    """A temporary file being written, hashed on the fly; :meth:`commit` moves it into place."""

    def __init__(self, store: BlobStore, max_bytes: int | None) -> None:
        self._store = store
        self._max = max_bytes
        fd, name = tempfile.mkstemp(dir=store.tmp, prefix="up-")
        self.path = Path(name)
        self._file = os.fdopen(fd, "wb")
        self._hash = hashlib.sha256()
        self.size = 0
        self.info: BlobInfo | None = None

    @property
    def sha256(self) -> str:
        if self.info is None:
            raise RuntimeError("the staged blob is still being written")
        return self.info.sha256

    def write(self, chunk: bytes) -> None:
        self.size += len(chunk)
        if self._max is not None and self.size > self._max:
            raise BlobTooLarge(
                f"upload is larger than the limit of {self._max} bytes "
                "(raise MAPYARD_MAX_UPLOAD_BYTES if the file is genuine)"
            )
        self._hash.update(chunk)
        self._file.write(chunk)

    def finish(self) -> BlobInfo:
        """Flush and fsync; the file stays in ``tmp`` until :meth:`commit`."""
        if self.info is None:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            self.info = BlobInfo(self._hash.hexdigest(), self.size)
        return self.info

    def commit(self) -> BlobInfo:
        info = self.finish()
        self._store.adopt(self.path, info.sha256)
        return info

    def discard(self) -> None:
        if not self._file.closed:
            self._file.close()
        self.path.unlink(missing_ok=True)


class BlobStore:
    """Immutable blobs named by their sha256 under one folder."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self.tmp = self.root / "tmp"
        self.tmp.mkdir(parents=True, exist_ok=True)

    def path(self, sha256: str) -> Path:
        if not SHA256.match(sha256):
            raise ParameterError(f"not a sha256 hex digest: {sha256!r}")
        return self.root / sha256[:2] / sha256[2:4] / sha256

    def exists(self, sha256: str) -> bool:
        return self.path(sha256).is_file()

    def stage(self, max_bytes: int | None = None) -> Staged:
        return Staged(self, max_bytes)

    def adopt(self, temporary: Path, sha256: str) -> None:
        """Rename an fsynced temporary file into place (idempotent for equal content)."""
        target = self.path(sha256)
        if target.is_file():
            temporary.unlink(missing_ok=True)
            return
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(temporary, target)
        _fsync_dir(target.parent)

    def put(self, data: bytes) -> BlobInfo:
        """Store ``data``; returns its sha256 and size."""
        sha = hashlib.sha256(data).hexdigest()
        if self.exists(sha):
            return BlobInfo(sha, len(data))
        staged = self.stage()
        try:
            staged.write(data)
            return staged.commit()
        except BaseException:
            staged.discard()
            raise

    async def put_stream(self, chunks: AsyncIterator[bytes], max_bytes: int) -> Staged:
        """Stream ``chunks`` into a fsynced temporary file (not yet committed)."""
        staged = self.stage(max_bytes)
        try:
            async for chunk in chunks:
                staged.write(chunk)
            staged.finish()
        except BaseException:
            staged.discard()
            raise
        return staged

    def read(self, sha256: str) -> bytes:
        return self.path(sha256).read_bytes()

    def delete(self, sha256: str) -> None:
        self.path(sha256).unlink(missing_ok=True)

    def all(self) -> Iterator[str]:
        """sha256 of every stored blob."""
        for first in self.root.iterdir():
            if first.name == "tmp" or not first.is_dir():
                continue
            for second in first.iterdir():
                for blob in second.iterdir():
                    if SHA256.match(blob.name):
                        yield blob.name

    def clean_temporary(self) -> int:
        """Remove temporary files left by a killed writer; returns how many."""
        count = 0
        for leftover in self.tmp.iterdir():
            leftover.unlink(missing_ok=True)
            count += 1
        return count
