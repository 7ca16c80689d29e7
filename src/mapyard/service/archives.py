"""Safe extraction of uploaded mesh archives (zip, tar, tar.gz) into a private folder.

Refused, with a message naming the member: absolute paths, ``..`` components, links and special
files, more than ``MAX_MEMBERS`` members, and more than ``max_bytes`` in total after decompression
(counted while writing, so a lying header or a zip bomb stops at the limit). Nothing is kept on
refusal: the caller's temporary folder is removed with everything in it.
"""

from __future__ import annotations

import io
import tarfile
import zipfile
from collections.abc import Iterator
from pathlib import Path, PurePosixPath
from typing import IO

from mapyard.errors import ParameterError

MAX_MEMBERS = 10000
CHUNK = 1 << 16


class ArchiveError(ParameterError):
    """An uploaded archive is malformed, too large, or tries to escape its folder."""


def _safe_name(name: str) -> PurePosixPath:
    path = PurePosixPath(name.replace("\\", "/"))
    if path.is_absolute() or (len(name) > 1 and name[1] == ":"):
        raise ArchiveError(f"archive member {name!r} has an absolute path")
    if any(part == ".." for part in path.parts):
        raise ArchiveError(f"archive member {name!r} leaves the archive's folder ('..')")
    return path


def _copy(source: IO[bytes], target: Path, budget: list[int], name: str) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    with target.open("wb") as out:
        while chunk := source.read(CHUNK):
            budget[0] -= len(chunk)
            if budget[0] < 0:
                raise ArchiveError(f"archive unpacks to more than the limit (at member {name!r})")
            out.write(chunk)


def _zip_members(data: bytes) -> Iterator[tuple[str, bool, IO[bytes] | None]]:
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        for info in archive.infolist():
            mode = (info.external_attr >> 16) & 0o170000
            if mode == 0o120000:
                raise ArchiveError(f"archive member {info.filename!r} is a symbolic link")
            if info.is_dir():
                yield info.filename, True, None
                continue
            with archive.open(info) as handle:
                yield info.filename, False, handle


def _tar_members(data: bytes) -> Iterator[tuple[str, bool, IO[bytes] | None]]:
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:*") as archive:
        for member in archive:
            if member.isdir():
                yield member.name, True, None
            elif not member.isfile():
                raise ArchiveError(f"archive member {member.name!r} is a link or special file")
            else:
                yield member.name, False, archive.extractfile(member)


def extract_archive(data: bytes, folder: Path, max_bytes: int) -> int:
    """Unpack a zip or tar (gzip/bz2/xz too) archive into ``folder``; returns the file count."""
    members = _zip_members(data) if data[:4] == b"PK\x03\x04" else _tar_members(data)
    budget, count = [max_bytes], 0
    try:
        for name, is_dir, handle in members:
            count += 1
            if count > MAX_MEMBERS:
                raise ArchiveError(f"archive has more than {MAX_MEMBERS} members")
            path = folder.joinpath(*_safe_name(name).parts)
            if is_dir:
                path.mkdir(parents=True, exist_ok=True)
            elif handle is not None:
                _copy(handle, path, budget, name)
    except (zipfile.BadZipFile, tarfile.TarError, EOFError, OSError) as exc:
        raise ArchiveError(f"mesh archive is not a readable zip or tar file: {exc}") from None
    return count
