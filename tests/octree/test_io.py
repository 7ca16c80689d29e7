"""The OctoMap codec: round trips, real files, the C++ library reading our files, hostile input."""

from __future__ import annotations

import gzip
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapyard.errors import MapFormatError
from mapyard.octree import (
    decode_octree,
    encode_bt,
    encode_ot,
    prune,
    read_octree,
    to_max_likelihood,
    write_octree,
)
from tests.conftest import data_file
from tests.octree.helpers import canonical, cpp_leaves, expand, random_tree

HEADER = b"# Octomap OcTree binary file\nid OcTree\nsize %d\nres 0.1\ndata\n"


def _reference_decode_bt(stream: bytes) -> list[tuple[tuple[int, int, int], int, bool]]:
    """Slow recursive reader written from OctoMap's ``readBinaryNode``."""
    leaves: list[tuple[tuple[int, int, int], int, bool]] = []
    pos = 0

    def node(key: tuple[int, int, int], depth: int) -> None:
        nonlocal pos
        word = stream[pos] | (stream[pos + 1] << 8)
        pos += 2
        size = 1 << (16 - depth - 1)
        inner = []
        for i in range(8):
            b0, b1 = (word >> (2 * i)) & 1, (word >> (2 * i + 1)) & 1
            child = (
                key[0] + (i & 1) * size,
                key[1] + ((i >> 1) & 1) * size,
                key[2] + ((i >> 2) & 1) * size,
            )
            if b0 and not b1:
                leaves.append((child, depth + 1, False))
            elif b1 and not b0:
                leaves.append((child, depth + 1, True))
            elif b0 and b1:
                inner.append(child)
        for child in inner:
            node(child, depth + 1)

    node((0, 0, 0), 0)
    return leaves


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 400))
def test_bt_decoder_matches_slow_reference(seed: int, n: int) -> None:
    tree = random_tree(np.random.default_rng(seed), n)
    data = encode_bt(tree)
    stream = data[data.index(b"data\n") + 5 :]
    ref = sorted(_reference_decode_bt(stream))
    got = decode_octree(data)
    mine = sorted(
        (tuple(int(v) for v in k), int(d), bool(o))
        for k, d, o in zip(got.keys, got.depths, got.occupied, strict=True)
    )
    assert mine == ref


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 300))
def test_bt_round_trip_keeps_every_voxel_state(seed: int, n: int) -> None:
    tree = random_tree(np.random.default_rng(seed), n)
    back = decode_octree(encode_bt(tree))
    assert expand(back) == expand(tree)
    # the writer prunes: no 8 equal siblings remain
    assert back.num_leaves <= tree.num_leaves


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), color=st.booleans())
def test_ot_round_trip_is_exact(seed: int, color: bool) -> None:
    tree = random_tree(np.random.default_rng(seed), 200, color=color, log_odds=True)
    back = decode_octree(encode_ot(tree))
    assert back.tree_type == tree.tree_type
    for a, b in zip(canonical(back), canonical(tree), strict=True):
        np.testing.assert_array_equal(a, b)


def test_prune_merges_equal_siblings_only() -> None:
    rng = np.random.default_rng(1)
    base = random_tree(rng, 1)
    k0 = (base.keys[0].astype(np.int64) // 2) * 2
    offsets = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)])
    keys = (k0 + offsets).astype(np.uint16)
    full = base.__class__(
        resolution=0.1,
        keys=keys,
        depths=np.full(8, 16, np.uint8),
        log_odds=np.full(8, 3.5, np.float32),
    )
    merged = prune(full)
    assert merged.num_leaves == 1 and merged.depths[0] == 15
    assert tuple(merged.keys[0]) == tuple(k0)
    values = np.full(8, 3.5, np.float32)
    values[5] = 1.0
    kept = prune(
        base.__class__(resolution=0.1, keys=keys, depths=np.full(8, 16, np.uint8), log_odds=values)
    )
    assert kept.num_leaves == 8


@pytest.mark.realdata
def test_geb079_counts_and_byte_identical_rewrite(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = data_file("octomap/geb079.bt")
    tree = read_octree(path)
    # figures from the data's README (counted by OctoMap)
    assert tree.num_nodes() == 532_566
    assert tree.num_leaves == 428_144
    assert int(tree.occupied.sum()) == 143_729
    lo, hi = tree.metric_bounds()
    np.testing.assert_allclose(lo, [-8.00, -7.52, -0.32], atol=1e-9)
    np.testing.assert_allclose(hi, [30.96, 7.44, 2.80], atol=1e-9)
    assert encode_bt(tree) == path.read_bytes()


@pytest.mark.realdata
def test_colour_header_on_binary_stream() -> None:
    tree = read_octree(data_file("octomap/fr_078_tidyup.bt"))
    assert tree.tree_type == "OcTree"  # a .bt stream has no colour, whatever the header says
    assert tree.num_nodes() == 1_054_880


@pytest.mark.realdata
@pytest.mark.octomap
def test_cpp_reads_our_files_identically(tmp_path, pyoctomap) -> None:  # type: ignore[no-untyped-def]
    tree = read_octree(data_file("octomap/geb079.bt"))
    bt = write_octree(tree, tmp_path / "g.bt")
    ot = write_octree(tree, tmp_path / "g.ot")
    for path, reader in ((bt, "readBinary"), (ot, "read")):
        cpp = pyoctomap.OcTree(0.1)
        if reader == "readBinary":
            assert cpp.readBinary(str(path))
        else:
            cpp = cpp.read(str(path))
        assert cpp.size() == tree.num_nodes()
        leaves = cpp_leaves(cpp, tree.resolution)
        keys, depths, values = canonical(tree)
        np.testing.assert_array_equal(leaves["keys"], keys)
        np.testing.assert_array_equal(leaves["depths"], depths)
        np.testing.assert_array_equal(leaves["log_odds"], values)


@pytest.mark.octomap
def test_we_read_cpp_files_identically(tmp_path, pyoctomap) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(7)
    cpp = pyoctomap.OcTree(0.1)
    points = rng.uniform(-2, 2, (300, 3))
    for p in points:
        cpp.updateNode(p, bool(rng.random() < 0.5))
    cpp.updateInnerOccupancy()
    cpp.write(str(tmp_path / "c.ot"))
    ref = cpp_leaves(cpp, 0.1)
    cpp.writeBinary(str(tmp_path / "c.bt"))  # converts the C++ tree to max likelihood
    ot = read_octree(tmp_path / "c.ot")
    keys, _, values = canonical(ot)
    np.testing.assert_array_equal(keys, ref["keys"])
    np.testing.assert_array_equal(values, ref["log_odds"])
    bt = read_octree(tmp_path / "c.bt")
    assert expand(bt) == expand(to_max_likelihood(ot))
    # our writer reproduces OctoMap's .ot stream (inner values: max of children)
    ours, theirs = encode_ot(ot), (tmp_path / "c.ot").read_bytes()
    assert ours[ours.index(b"data\n") :] == theirs[theirs.index(b"data\n") :]


@pytest.mark.octomap
def test_colour_ot_read_by_cpp(tmp_path, pyoctomap) -> None:  # type: ignore[no-untyped-def]
    tree = random_tree(np.random.default_rng(3), 150, color=True, log_odds=True)
    path = write_octree(tree, tmp_path / "c.ot")
    cpp = pyoctomap.ColorOcTree(0.1).read(str(path))
    assert cpp.size() == tree.num_nodes()
    leaves = cpp_leaves(cpp, 0.1)
    keys, _, values, colors = canonical(tree)
    np.testing.assert_array_equal(leaves["keys"], keys)
    np.testing.assert_array_equal(leaves["log_odds"], values)
    np.testing.assert_array_equal(leaves["colors"], colors)


def test_gzip_and_suffixes(tmp_path) -> None:  # type: ignore[no-untyped-def]
    tree = random_tree(np.random.default_rng(5), 100, log_odds=True)
    for name in ("t.bt.gz", "t.ot.gz"):
        path = write_octree(tree, tmp_path / name)
        assert path.read_bytes()[:2] == b"\x1f\x8b"
        back = read_octree(path)
        assert expand(back) == expand(tree)


def test_header_comments_and_any_order() -> None:
    tree = random_tree(np.random.default_rng(2), 50)
    data = encode_bt(tree)
    body = data[data.index(b"data\n") + 5 :]
    size = decode_octree(data).num_nodes()
    header = (
        b"# Octomap OcTree binary file\n# a comment\nres 0.1\n#another\nsize %d\n"
        b"foo bar\nid OcTree\ndata\n" % size
    )
    assert expand(decode_octree(header + body)) == expand(decode_octree(data))


def _valid_bt() -> bytes:
    return encode_bt(random_tree(np.random.default_rng(11), 80))


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d[: len(d) - 3], "truncated"),
        (lambda d: d[:-1], "truncated"),
        (lambda d: d + b"\x00\x00", "trailing"),
        (lambda d: d.replace(b"res 0.1", b"res 0"), "resolution"),
        (lambda d: d.replace(b"res 0.1", b"res -0.1"), "resolution"),
        (lambda d: d.replace(b"res 0.1", b"res nan"), "resolution"),
        (lambda d: d.replace(b"id OcTree", b"id CountingOcTree"), "unknown tree id"),
        (lambda d: d.replace(b"# Octomap OcTree binary", b"# Something else"), "not an OctoMap"),
        (lambda d: d.replace(b"\ndata\n", b"\ndada\n"), "no 'data' line"),
        (lambda d: d.replace(b"size ", b"size 4000000000 x"), "claims"),
        (lambda d: d.replace(b"size ", b"size 1"), "header says"),
        (lambda d: d.replace(b"size ", b"size -"), "non-negative integer"),
    ],
)
def test_bad_input_raises_map_format_error(mutate, message, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "bad.bt"
    path.write_bytes(mutate(_valid_bt()))
    with pytest.raises(MapFormatError, match=message) as info:
        read_octree(path)
    assert str(path) in str(info.value)


def test_error_names_byte_offset_of_truncation(tmp_path) -> None:  # type: ignore[no-untyped-def]
    data = _valid_bt()
    path = tmp_path / "cut.bt"
    path.write_bytes(data[: len(data) - 4])
    with pytest.raises(MapFormatError) as info:
        read_octree(path)
    assert info.value.offset is not None and info.value.offset <= len(data) - 4


def test_every_truncation_is_an_error() -> None:
    data = _valid_bt()
    start = data.index(b"data\n") + 5
    for cut in range(0, len(data) - 1, 7):
        if cut == start:
            continue
        with pytest.raises(MapFormatError):
            decode_octree(data[:cut])


def test_random_garbage_never_crashes() -> None:
    rng = np.random.default_rng(0)
    outcomes = {"decoded": 0, "rejected": 0}
    for _ in range(200):
        body = rng.integers(0, 256, int(rng.integers(0, 400)), dtype=np.uint8).tobytes()
        try:
            tree = decode_octree(HEADER % len(body) + body)
        except MapFormatError:
            outcomes["rejected"] += 1
        else:  # whatever decodes must be a consistent tree
            assert tree.num_leaves <= 4 * len(body)
            outcomes["decoded"] += 1
    assert outcomes["rejected"] > 0


def test_ot_rejects_nan_values() -> None:
    tree = random_tree(np.random.default_rng(4), 10, log_odds=True)
    data = bytearray(encode_ot(tree))
    start = data.index(b"data\n") + 5
    data[start : start + 4] = np.float32(math.nan).tobytes()
    with pytest.raises(MapFormatError, match="NaN"):
        decode_octree(bytes(data))


def test_gzip_bomb_is_bounded(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "bomb.bt"
    path.write_bytes(gzip.compress(HEADER % 1 + b"\x00" * (4 << 20)))
    from mapyard.octree.io import read_bytes

    with pytest.raises(MapFormatError, match="limit"):
        read_bytes(path, max_bytes=1 << 20)


def test_missing_file_is_a_map_format_error(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(MapFormatError, match="cannot read"):
        read_octree(tmp_path / "none.bt")
