"""Readers of point cloud files: PCD v0.7 (PCL) and PLY (Stanford), x/y/z only.

Both return (N, 3) float64 points in the file's frame, metres; other fields are skipped. The files
carry no sensor origin that insertion could trust (PCD's ``VIEWPOINT`` is often left at zero), so
the caller supplies it to ``insert_scans``.

Supported: PCD ``DATA ascii`` and ``DATA binary`` (``binary_compressed`` is refused with a hint);
PLY ``ascii``, ``binary_little_endian`` and ``binary_big_endian`` whose vertex element has scalar
properties. Counts in the header are checked against the file's size before anything is
allocated; errors name the file and the byte offset.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import MapFormatError, ParameterError
from mapyard.octree.io import DEFAULT_MAX_BYTES, read_bytes

F64 = NDArray[np.float64]
MAX_HEADER = 1 << 16
MAX_TOKEN = 64  # characters of one number in a text body
PCD_KEYS = {"VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS",
            "DATA"}  # fmt: skip
PCD_TYPES = {
    ("F", 4): "f4", ("F", 8): "f8",
    ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8",
    ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8",
}  # fmt: skip
PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip


def read_point_cloud(
    path: str | os.PathLike[str], *, keep_invalid: bool = False, max_bytes: int = DEFAULT_MAX_BYTES
) -> F64:
    """Read a ``.pcd`` or ``.ply`` file, by suffix (``.gz`` allowed); see :func:`read_pcd`."""
    suffixes = [s.lower() for s in Path(path).suffixes if s.lower() != ".gz"]
    kind = suffixes[-1] if suffixes else ""
    if kind == ".pcd":
        return read_pcd(path, keep_invalid=keep_invalid, max_bytes=max_bytes)
    if kind == ".ply":
        return read_ply(path, keep_invalid=keep_invalid, max_bytes=max_bytes)
    raise ParameterError(
        f"cannot tell the point cloud format of {Path(path).name!r}: use .pcd or .ply"
    )


def read_pcd(
    path: str | os.PathLike[str], *, keep_invalid: bool = False, max_bytes: int = DEFAULT_MAX_BYTES
) -> F64:
    """Read the x, y, z fields of a PCD v0.7 file.

    Args:
        path: the file.
        keep_invalid: keep points with a NaN or infinite coordinate (organised clouds mark
            missing returns so); by default they are dropped.
        max_bytes: refuse larger files.

    Returns:
        (N, 3) float64 points, metres, in the cloud's frame.

    Raises:
        MapFormatError: on a malformed, truncated or unsupported file.
    """
    return decode_pcd(read_bytes(path, max_bytes), path=str(path), keep_invalid=keep_invalid)


def decode_pcd(data: bytes, *, path: str = "<bytes>", keep_invalid: bool = False) -> F64:
    """Decode the bytes of a PCD file. See :func:`read_pcd`."""
    header, start = _pcd_header(data, path)
    fields = header.get("FIELDS")
    if fields is None:
        raise MapFormatError("header lacks FIELDS", path=path)
    n_fields = len(fields)
    sizes = _pcd_ints(header, "SIZE", n_fields, path)
    types = header.get("TYPE", [])
    counts = _pcd_ints(header, "COUNT", n_fields, path) if "COUNT" in header else [1] * n_fields
    if len(types) != n_fields:
        raise MapFormatError(f"TYPE has {len(types)} entries for {n_fields} fields", path=path)
    n_points = _pcd_points(header, path)
    xyz = _xyz_fields(fields, counts, path)
    mode = header["DATA"][0].lower()
    if mode == "ascii":
        values = _parse_ascii(data[start:], n_points, sum(counts), start, path)
        first_column = np.concatenate([[0], np.cumsum(counts)[:-1]])
        points = values[:, first_column[xyz]]
    elif mode == "binary":
        dtype = _pcd_dtype(fields, types, sizes, counts, path)
        records = _records(data, start, n_points, dtype, "points", path)
        points = np.stack([records[f"f{i}"].astype(np.float64) for i in xyz], axis=1)
    elif mode == "binary_compressed":
        raise MapFormatError(
            "DATA binary_compressed is not supported; convert the file with "
            "`pcl_convert_pcd_ascii_binary in.pcd out.pcd 1` (binary) first",
            path=path,
        )
    else:
        raise MapFormatError(f"unknown DATA kind {mode!r}", path=path)
    return _finish(points, keep_invalid)


def _pcd_dtype(
    fields: list[str], types: list[str], sizes: list[int], counts: list[int], path: str
) -> np.dtype:
    """Record dtype of ``DATA binary``: fields packed in order, little-endian, named f0, f1, ..."""
    formats = []
    for name, t, size, count in zip(fields, types, sizes, counts, strict=True):
        code = PCD_TYPES.get((t.upper(), size))
        if code is None:
            raise MapFormatError(f"field {name!r} has unsupported TYPE {t} SIZE {size}", path=path)
        formats.append(f"({count},)<{code}" if count > 1 else f"<{code}")
    return np.dtype({"names": [f"f{i}" for i in range(len(fields))], "formats": formats})


def _pcd_header(data: bytes, path: str) -> tuple[dict[str, list[str]], int]:
    """Header keywords and their values, and the offset of the first data byte."""
    header: dict[str, list[str]] = {}
    pos = 0
    while True:
        end = data.find(b"\n", pos, MAX_HEADER)
        if end < 0:
            raise MapFormatError("header has no DATA line (or is longer than 64 KiB)", path=path)
        words = data[pos:end].decode("ascii", "replace").split()
        if words and not words[0].startswith("#"):
            key = words[0].upper()
            if key not in PCD_KEYS:
                raise MapFormatError(
                    f"unknown header keyword {words[0][:40]!r} (is this a PCD file?)",
                    path=path,
                    offset=pos,
                )
            header[key] = words[1:]
            if key == "DATA":
                if len(words) < 2:
                    raise MapFormatError("DATA line names no format", path=path, offset=pos)
                return header, end + 1
        pos = end + 1


def _pcd_ints(header: dict[str, list[str]], key: str, n: int, path: str) -> list[int]:
    values = header.get(key)
    if values is None or len(values) != n:
        raise MapFormatError(f"{key} must have one entry per field ({n})", path=path)
    try:
        out = [int(v) for v in values]
    except ValueError as exc:
        raise MapFormatError(f"{key} entries must be integers, got {values}", path=path) from exc
    if any(v <= 0 for v in out):
        raise MapFormatError(f"{key} entries must be positive, got {values}", path=path)
    return out


def _pcd_points(header: dict[str, list[str]], path: str) -> int:
    """POINTS, checked against WIDTH x HEIGHT."""
    try:
        width = int(header["WIDTH"][0])
        height = int(header.get("HEIGHT", ["1"])[0])
        points = int(header.get("POINTS", [str(width * height)])[0])
    except (KeyError, IndexError, ValueError) as exc:
        raise MapFormatError("WIDTH, HEIGHT and POINTS must be integers", path=path) from exc
    if width < 0 or height < 0 or points != width * height:
        raise MapFormatError(
            f"POINTS {points} differs from WIDTH x HEIGHT = {width} x {height}", path=path
        )
    return points


def _xyz_fields(names: list[str], counts: list[int], path: str) -> list[int]:
    """Indices of the x, y and z fields, each of which must hold one value per point."""
    indices = []
    for axis in ("x", "y", "z"):
        if axis not in names:
            raise MapFormatError(f"cloud has no {axis!r} field (fields: {names})", path=path)
        i = names.index(axis)
        if counts[i] != 1:
            raise MapFormatError(f"field {axis!r} has COUNT {counts[i]}, expected 1", path=path)
        indices.append(i)
    return indices


def _parse_ascii(block: bytes, n_rows: int, n_cols: int, offset: int, path: str) -> F64:
    """(n_rows, n_cols) float64 from whitespace-separated text, one row per line."""
    lines = [line for line in block.split(b"\n") if line.strip()]
    if len(lines) != n_rows:
        raise MapFormatError(
            f"header announces {n_rows} rows but the text holds {len(lines)}",
            path=path,
            offset=offset,
        )
    tokens = b" ".join(lines).split()
    if len(tokens) != n_rows * n_cols:
        raise MapFormatError(
            f"expected {n_rows} rows of {n_cols} values, found {len(tokens)} values",
            path=path,
            offset=offset,
        )
    # numpy sizes a bytes array by its longest entry: one huge token must not blow memory up
    longest = max(map(len, tokens), default=0)
    if longest > MAX_TOKEN:
        raise MapFormatError(f"a value is {longest} characters long", path=path, offset=offset)
    try:
        values = np.array(tokens, dtype=np.bytes_).astype(np.float64)
    except ValueError as exc:
        raise MapFormatError(
            f"non-numeric value in the data: {exc}", path=path, offset=offset
        ) from exc
    return values.reshape(n_rows, n_cols)


def _records(
    data: bytes, start: int, count: int, dtype: np.dtype, what: str, path: str
) -> NDArray[np.void]:
    """``count`` binary records from ``start`` (checked against the bytes that follow)."""
    need = count * dtype.itemsize
    have = len(data) - start
    if need > have:
        raise MapFormatError(
            f"header announces {count} {what} ({need} bytes) but only {have} bytes follow",
            path=path,
            offset=start,
        )
    return np.frombuffer(data, dtype, count, start)


def _finish(points: F64, keep_invalid: bool) -> F64:
    points = np.ascontiguousarray(points, dtype=np.float64)
    if keep_invalid:
        return points
    return points[np.isfinite(points).all(axis=1)]


def read_ply(
    path: str | os.PathLike[str], *, keep_invalid: bool = False, max_bytes: int = DEFAULT_MAX_BYTES
) -> F64:
    """Read the vertex x, y, z of a PLY file (ascii or binary). See :func:`read_pcd`."""
    return decode_ply(read_bytes(path, max_bytes), path=str(path), keep_invalid=keep_invalid)


def decode_ply(data: bytes, *, path: str = "<bytes>", keep_invalid: bool = False) -> F64:
    """Decode the bytes of a PLY file. See :func:`read_ply`."""
    fmt, elements, start = _ply_header(data, path)
    before = []
    for name, count, props in elements:
        if name == "vertex":
            break
        before.append((name, count, props))
    else:
        raise MapFormatError("file has no vertex element", path=path)
    names = [p for p, _ in props]
    if any(t == "list" for _, t in props):
        raise MapFormatError("vertex element with list properties is not supported", path=path)
    xyz = _xyz_fields(names, [1] * len(names), path)
    if fmt == "ascii":
        skip = sum(c for _, c, _ in before)
        lines = data[start:].split(b"\n", skip + count)
        block = b"\n".join(lines[skip : skip + count])
        values = _parse_ascii(block, count, len(names), start, path)
        return _finish(values[:, xyz], keep_invalid)
    order = "<" if fmt == "binary_little_endian" else ">"
    for name, n, p in before:
        if any(t == "list" for _, t in p):
            raise MapFormatError(
                f"element {name!r} before the vertices has list properties", path=path
            )
        start += n * np.dtype([(q, order + t) for q, t in p]).itemsize
    dtype = np.dtype([(q, order + t) for q, t in props])
    records = _records(data, start, count, dtype, "vertices", path)
    points = np.stack([records[names[i]].astype(np.float64) for i in xyz], axis=1)
    return _finish(points, keep_invalid)


def _ply_header(
    data: bytes, path: str
) -> tuple[str, list[tuple[str, int, list[tuple[str, str]]]], int]:
    """Format, elements ``(name, count, [(property, numpy code or 'list')])``, data offset."""
    if not data.startswith(b"ply"):
        raise MapFormatError("not a PLY file: it must start with 'ply'", path=path, offset=0)
    end = data.find(b"end_header", 0, MAX_HEADER)
    if end < 0:
        raise MapFormatError("header has no end_header line (or is longer than 64 KiB)", path=path)
    newline = data.find(b"\n", end)
    start = len(data) if newline < 0 else newline + 1
    fmt = ""
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    for line in data[:end].decode("ascii", "replace").splitlines()[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif (
            words[0] == "element" and len(words) == 3 and words[2].isascii() and words[2].isdigit()
        ):
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements and len(words) >= 3:
            kind = "list" if words[1] == "list" else PLY_TYPES.get(words[1])
            if kind is None:
                raise MapFormatError(f"unknown property type {words[1]!r}", path=path)
            elements[-1][2].append((words[-1], kind))
        else:
            raise MapFormatError(f"malformed header line {line!r}", path=path)
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MapFormatError(f"unknown PLY format {fmt!r}", path=path)
    return fmt, elements, start
