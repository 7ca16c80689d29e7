"""OctoMap file codec: ``.bt`` (binary, maximum likelihood) and ``.ot`` (full, log-odds per node).

Both formats are a short text header followed by a depth-first stream of nodes (see
``_kernels.py``). Files may be gzip-compressed. The reader never trusts the header's node count for
allocation: it counts the stream first, so memory stays bounded by the file's real size.
"""

from __future__ import annotations

import gzip
import math
import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mapyard.errors import MapFormatError, ParameterError
from mapyard.fileio import atomic_write
from mapyard.octree import _kernels
from mapyard.octree.structure import check_leaves, inner_nodes, morton, prune, to_max_likelihood
from mapyard.octree.tree import DEFAULT_SENSOR_MODEL, OcTree, SensorModel

BT_MAGIC = b"# Octomap OcTree binary file"
OT_MAGIC = b"# Octomap OcTree file"
COMMENT = b"# (feel free to add / change comments, but leave the first line as it is!)\n#\n"
BT_IDS = {
    "OcTree": "OcTree",
    "1": "OcTree",
    "ColorOcTree": "ColorOcTree",
    "OcTreeStamped": "OcTree",
}
OT_IDS = {"OcTree": "OcTree", "1": "OcTree", "ColorOcTree": "ColorOcTree"}
MAX_HEADER = 1 << 16
DEFAULT_MAX_BYTES = 4 << 30

_ERRORS = {
    _kernels.ERR_TRUNCATED: "stream ends inside a node (truncated file)",
    _kernels.ERR_TOO_DEEP: "node below the maximum depth 16 claims children",
    _kernels.ERR_EMPTY_INNER: "inner node without children",
    _kernels.ERR_BAD_VALUE: "log-odds value is NaN or infinite",
}


@dataclass(frozen=True, slots=True)
class Header:
    """The text header of an OctoMap file.

    Attributes:
        binary: ``.bt`` (True) or ``.ot`` (False).
        tree_id: the ``id`` line as written (``ColorOcTree`` may head a plain ``.bt`` stream).
        size: number of nodes the header claims.
        resolution: metres.
        data_offset: byte offset of the first stream byte.
    """

    binary: bool
    tree_id: str
    size: int
    resolution: float
    data_offset: int


def read_bytes(path: str | os.PathLike[str], max_bytes: int = DEFAULT_MAX_BYTES) -> bytes:
    """File contents, gunzipped if they start with the gzip magic, at most ``max_bytes``."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as exc:
        raise MapFormatError(f"cannot read: {exc.strerror}", path=str(p)) from exc
    if len(raw) > max_bytes:
        raise MapFormatError(f"file is larger than the limit of {max_bytes} bytes", path=str(p))
    if raw[:2] != b"\x1f\x8b":
        return raw
    d = zlib.decompressobj(wbits=zlib.MAX_WBITS | 16)
    try:
        out = d.decompress(raw, max_bytes + 1)
    except zlib.error as exc:
        raise MapFormatError(f"corrupt gzip data: {exc}", path=str(p)) from exc
    if len(out) > max_bytes or d.unconsumed_tail:
        raise MapFormatError(f"gunzipped data exceed the limit of {max_bytes} bytes", path=str(p))
    if not d.eof:
        raise MapFormatError("gzip stream is truncated", path=str(p), offset=len(raw))
    return out


def parse_header(data: bytes, path: str = "<bytes>") -> Header:
    """Parse the header the way OctoMap's ``AbstractOcTree::readHeader`` does.

    Tokens are whitespace separated; ``#`` starts a comment to the end of the line; ``id``, ``size``
    and ``res`` may come in any order; unknown keywords skip their line; ``data`` ends the header.
    """
    first_end = data.find(b"\n", 0, MAX_HEADER)
    first = data[: first_end if first_end >= 0 else min(len(data), 64)]
    if first.startswith(BT_MAGIC):
        binary = True
    elif first.startswith(OT_MAGIC):
        binary = False
    else:
        raise MapFormatError(
            f"not an OctoMap file: first line must start with {BT_MAGIC.decode()!r} or "
            f"{OT_MAGIC.decode()!r}, found {first[:40]!r}",
            path=path,
            offset=0,
        )
    fields: dict[str, tuple[str, int]] = {}
    pos = first_end + 1
    while True:
        line_end = data.find(b"\n", pos, MAX_HEADER + 1)
        if line_end < 0:
            raise MapFormatError("header has no 'data' line", path=path, offset=pos)
        words = data[pos:line_end].split()
        if words and words[0] == b"data":
            data_offset = line_end + 1
            break
        if words and not words[0].startswith(b"#") and words[0] in (b"id", b"size", b"res"):
            if len(words) < 2:
                raise MapFormatError(
                    f"header keyword {words[0].decode()!r} has no value", path=path, offset=pos
                )
            fields[words[0].decode()] = (words[1].decode("ascii", "replace"), pos)
        pos = line_end + 1
    return Header(binary, *_check_fields(fields, binary, path), data_offset=data_offset)


def _check_fields(
    fields: dict[str, tuple[str, int]], binary: bool, path: str
) -> tuple[str, int, float]:
    for key in ("id", "size", "res"):
        if key not in fields:
            raise MapFormatError(f"header lacks the {key!r} line", path=path)
    tree_id, id_at = fields["id"]
    known = BT_IDS if binary else OT_IDS
    if tree_id not in known:
        raise MapFormatError(
            f"unknown tree id {tree_id!r}; supported: {', '.join(sorted(set(known) - {'1'}))}",
            path=path,
            offset=id_at,
        )
    size_text, size_at = fields["size"]
    if not size_text.isdigit():
        raise MapFormatError(
            f"size must be a non-negative integer, got {size_text!r}", path=path, offset=size_at
        )
    res_text, res_at = fields["res"]
    try:
        res = float(res_text)
    except ValueError:
        res = math.nan
    if not (math.isfinite(res) and res > 0):
        raise MapFormatError(
            f"resolution must be a finite positive number, got {res_text!r}",
            path=path,
            offset=res_at,
        )
    return tree_id, int(size_text), res


def read_octree(
    path: str | os.PathLike[str],
    *,
    sensor_model: SensorModel = DEFAULT_SENSOR_MODEL,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> OcTree:
    """Read an OctoMap ``.bt`` or ``.ot`` file (gzip too), telling them apart by their header.

    ``.bt`` leaves get the clamping log-odds (``sensor_model.clamp_max`` / ``clamp_min``) as
    OctoMap's ``readBinary`` gives them. A ``.bt`` whose header says ``ColorOcTree`` is read as a
    plain ``OcTree``: the binary stream carries no colour.

    Raises:
        MapFormatError: naming the file, the byte offset and what was expected.
    """
    data = read_bytes(path, max_bytes)
    return decode_octree(data, path=str(path), sensor_model=sensor_model)


def decode_octree(
    data: bytes, *, path: str = "<bytes>", sensor_model: SensorModel = DEFAULT_SENSOR_MODEL
) -> OcTree:
    """Decode the bytes of an OctoMap file (already gunzipped). See :func:`read_octree`."""
    header = parse_header(data, path)
    buf = np.frombuffer(data, dtype=np.uint8)
    start = header.data_offset
    record = 8 if header.tree_id == "ColorOcTree" else 5
    stream = len(data) - start
    # every 2 stream bytes of .bt hold at most 8 children; every .ot record holds one node
    most = 1 + 4 * stream if header.binary else stream // record
    if header.size > most:
        raise MapFormatError(
            f"header claims {header.size} nodes but the {stream}-byte stream can hold "
            f"at most {most}",
            path=path,
            offset=start,
        )
    tree_type = "OcTree" if header.binary else OT_IDS[header.tree_id]
    if header.size == 0:
        if stream:
            raise MapFormatError(
                f"{stream} bytes after the header of an empty tree", path=path, offset=start
            )
        return _empty(header.resolution, tree_type, sensor_model)
    if header.binary:
        # N nodes hold at most N - (N - 1) / 8 leaves (each inner node has at most 8 children)
        cap = min(most, header.size - (header.size - 1) // 8) + 8
        keys = np.empty((cap, 3), np.uint16)
        depths = np.empty(cap, np.uint8)
        values = np.empty(cap, np.float32)
        err, end, n, nodes = _kernels.decode_bt(
            buf,
            start,
            keys,
            depths,
            values,
            np.float32(sensor_model.log_clamp_min),
            np.float32(sensor_model.log_clamp_max),
        )
        values = values[:n]
        colors = None
    else:
        cap = min(most, header.size)
        keys = np.empty((cap, 3), np.uint16)
        depths = np.empty(cap, np.uint8)
        values = np.empty(cap, np.float32)
        colors = np.empty((cap, 3), np.uint8)
        err, end, n, nodes = _kernels.decode_ot(buf, start, record, keys, depths, values, colors)
        values = values[:n]
        colors = colors[:n] if tree_type == "ColorOcTree" else None
    if err == _kernels.ERR_TOO_MANY:
        raise MapFormatError(
            f"stream holds more nodes than the {header.size} the header says", path=path, offset=end
        )
    if err:
        raise MapFormatError(_ERRORS[err], path=path, offset=int(end))
    if end != len(data):
        raise MapFormatError(
            f"{len(data) - end} trailing bytes after the last node", path=path, offset=end
        )
    if nodes != header.size:
        raise MapFormatError(
            f"header says {header.size} nodes but the stream holds {nodes}", path=path, offset=start
        )
    return OcTree(
        resolution=header.resolution,
        keys=keys[:n],
        depths=depths[:n],
        log_odds=values,
        colors=colors,
        tree_type=tree_type,
        sensor_model=sensor_model,
    )


def _empty(resolution: float, tree_type: str, sensor_model: SensorModel) -> OcTree:
    return OcTree(
        resolution=resolution,
        keys=np.zeros((0, 3), np.uint16),
        depths=np.zeros(0, np.uint8),
        log_odds=np.zeros(0, np.float32),
        colors=np.zeros((0, 3), np.uint8) if tree_type == "ColorOcTree" else None,
        tree_type=tree_type,
        sensor_model=sensor_model,
    )


def encode_bt(tree: OcTree) -> bytes:
    """Bytes of a ``.bt`` file, as OctoMap's ``writeBinary``: max likelihood, pruned, streamed."""
    check_leaves(tree)
    ml = prune(to_max_likelihood(tree))
    body = b""
    size = 0
    if ml.num_leaves:
        inner = inner_nodes(ml)
        body = inner.child_codes.astype("<u2").tobytes()
        size = len(inner.depths) + ml.num_leaves
    return _header(BT_MAGIC, "OcTree", size, tree.resolution) + body


def encode_ot(tree: OcTree) -> bytes:
    """Bytes of an ``.ot`` file, as OctoMap's ``write``: every node with its value, unpruned."""
    check_leaves(tree)
    if tree.num_leaves == 0:
        return _header(OT_MAGIC, tree.tree_type, 0, tree.resolution)
    inner = inner_nodes(tree)
    color = tree.tree_type == "ColorOcTree"
    n_inner, n_leaf = len(inner.depths), tree.num_leaves
    fields: list[tuple[str, str] | tuple[str, str, tuple[int]]] = [("value", "<f4")]
    if color:
        fields.append(("rgb", "u1", (3,)))
    fields.append(("children", "u1"))
    records = np.zeros(n_inner + n_leaf, dtype=np.dtype(fields))
    keys = np.concatenate([inner.keys, tree.keys.astype(np.int64)])
    depths = np.concatenate([inner.depths, tree.depths.astype(np.int64)])
    order = np.lexsort((depths, morton(keys)))
    records["value"] = np.concatenate([inner.log_odds, tree.log_odds])[order]
    records["children"] = np.concatenate([inner.child_mask, np.zeros(n_leaf, np.int64)])[order]
    if color:
        records["rgb"] = np.concatenate([inner.colors, tree.colors])[order]
    return _header(OT_MAGIC, tree.tree_type, n_inner + n_leaf, tree.resolution) + records.tobytes()


def _header(magic: bytes, tree_id: str, size: int, resolution: float) -> bytes:
    return (
        magic + b"\n" + COMMENT + f"id {tree_id}\nsize {size}\nres {resolution!r}\ndata\n".encode()
    )


def write_octree(
    tree: OcTree,
    path: str | os.PathLike[str],
    *,
    binary: bool | None = None,
    durable: bool = False,
) -> Path:
    """Write ``tree`` to ``path`` as ``.bt`` or ``.ot`` (chosen by ``binary``, else by the suffix;
    a trailing ``.gz`` compresses). Written to a temporary file and renamed, so a reader never sees
    half a file; with ``durable`` fsynced before the rename.
    """
    p = Path(path)
    suffixes = [s.lower() for s in p.suffixes]
    gz = bool(suffixes) and suffixes[-1] == ".gz"
    kind = suffixes[-2] if gz and len(suffixes) > 1 else (suffixes[-1] if suffixes else "")
    if binary is None:
        if kind not in (".bt", ".ot"):
            raise ParameterError(
                f"cannot tell the format from {p.name!r}: use .bt or .ot (optionally .gz)"
            )
        binary = kind == ".bt"
    data = encode_bt(tree) if binary else encode_ot(tree)
    if gz:
        data = gzip.compress(data, compresslevel=6, mtime=0)
    atomic_write(p, data, durable=durable)
    return p
