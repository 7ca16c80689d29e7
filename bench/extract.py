"""Speed benchmark of 3D-to-2D extraction: mapyard side by side with OctoMap's C++ library.

For each ``.bt`` map, both programs do the same four steps: read the file, build the slice map at
one height, build the projection of a height band, and write both as map_server PGM + YAML. The
anchor is ``bench/octomap_extract.cpp``: Debian's liboctomap (``OcTree::readBinary``, the leaf
iterator, octomap_server's ``update2DMap`` painting), built here into ``bench/build/``.

The two run alternately in separate processes, ``--rounds`` times per map, each doing the steps
``--inner`` times; every figure is the median over all of them. mapyard runs in a subprocess of this
script (``--worker``) that imports, warms its numba kernels up on a tiny tree (so no compilation or
cache loading is timed), then runs; besides its peak RSS it reports its RSS after ``import numba``,
after mapyard's imports and with the kernels loaded, so that numba's own baseline shows apart from
the data. After the runs, the PGMs of the two programs must match cell for cell, or the script fails
(exit status 2), as it does when liboctomap-dev or g++ is missing.

A second part (``--cli`` alone, skipped by ``--no-cli``) times a whole ``mapyard extract`` command
and the start-up costs it is made of (interpreter, ``import numba``, first kernel calls).

Peak RSS is each process's own ``VmHWM``: ``getrusage``'s ``ru_maxrss`` of a child starts at the
RSS of the parent that forked it (Linux keeps it across exec), so it would overstate a small child.

Usage: ``.venv/bin/python bench/extract.py [--rounds 5] [--inner 3] [--extra FILE[:Z:ZLO:ZHI]]``.
Writes ``bench/out/extract.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
BUILD = BENCH / "build"
OUT = BENCH / "out"
CPP_SOURCE = BENCH / "octomap_extract.cpp"
CPP_BINARY = BUILD / "octomap_extract"
DATA = ROOT.parent / "shared" / "data" / "octomap"
LARGE_MAP = OUT / "spherical_fine.bt"
STEPS = ("read", "slice", "project", "write", "total")
STEP_NAMES = {
    "read": "read .bt",
    "slice": "slice map",
    "project": "band projection",
    "write": "write both maps",
    "total": "end to end",
}
PROBE_KEYS = (
    "import_numba", "import_mapyard", "first_call", "second_call", "exit", "process_wall",
    "cache_hits", "cache_misses",
)  # fmt: skip
ORIGIN_TOLERANCE = 1e-6  # the anchor writes the YAML with map_saver's %f


@dataclass(frozen=True)
class Case:
    """A map file and the heights to extract at (metres, tree frame)."""

    path: Path
    slice_z: float
    band: tuple[float, float]

    @property
    def name(self) -> str:
        return self.path.stem


def fail(message: str) -> NoReturn:
    print(f"bench/extract.py: {message}", file=sys.stderr)
    raise SystemExit(2)


# --- the C++ anchor -----------------------------------------------------------------------------


def octomap_flags() -> list[str]:
    """Compiler and linker flags of liboctomap, failing clearly when it is not installed."""
    if shutil.which("pkg-config"):
        found = subprocess.run(
            ["pkg-config", "--cflags", "--libs", "octomap"], capture_output=True, text=True
        )
        if found.returncode == 0:
            return found.stdout.split()
    if not Path("/usr/include/octomap/OcTree.h").exists():
        fail(
            "the OctoMap C++ library is missing: install liboctomap-dev "
            "(Debian/Ubuntu: apt-get install liboctomap-dev), needed for the anchor"
        )
    return ["-loctomap", "-loctomath"]


def build_anchor() -> Path:
    """Compile ``octomap_extract.cpp`` into ``bench/build/`` unless the binary is up to date."""
    if CPP_BINARY.exists() and CPP_BINARY.stat().st_mtime >= CPP_SOURCE.stat().st_mtime:
        return CPP_BINARY
    compiler = shutil.which("g++") or shutil.which("c++")
    if compiler is None:
        fail("no C++ compiler (g++) found: it is needed to build the OctoMap anchor")
    BUILD.mkdir(parents=True, exist_ok=True)
    cmd = [compiler, "-O2", "-std=c++17", str(CPP_SOURCE), *octomap_flags(), "-o", str(CPP_BINARY)]
    print("building the anchor:", " ".join(cmd), file=sys.stderr)
    built = subprocess.run(cmd, capture_output=True, text=True)
    if built.returncode != 0:
        fail(f"building {CPP_SOURCE.name} failed (is liboctomap-dev installed?):\n{built.stderr}")
    return CPP_BINARY


def run_anchor(case: Case, out: Path, inner: int) -> dict[str, Any]:
    cmd = [
        str(CPP_BINARY), str(case.path), "--slice", repr(case.slice_z),
        "--band", repr(case.band[0]), repr(case.band[1]), "--out", str(out),
        "--repeat", str(inner),
    ]  # fmt: skip
    return run_json(cmd, "octomap_extract")


# --- mapyard, in a worker process ---------------------------------------------------------------


def status_kb(field: str = "VmRSS:") -> int:
    """A line of ``/proc/self/status`` in kB: ``VmRSS:`` now, ``VmHWM:`` the peak."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field):
                return int(line.split()[1])
    return -1


def kernel_state() -> dict[str, dict[str, int]]:
    """Per numba kernel of the read and extraction paths: signatures, cache hits and misses."""
    from mapyard.extraction import _kernels as extraction_kernels
    from mapyard.octree import _kernels as octree_kernels

    state = {}
    for module in (octree_kernels, extraction_kernels):
        for name, obj in vars(module).items():
            if hasattr(obj, "signatures") and hasattr(obj, "stats"):
                state[f"{module.__name__}.{name}"] = {
                    "signatures": len(obj.signatures),
                    "cache_hits": sum(obj.stats.cache_hits.values()),
                    "cache_misses": sum(obj.stats.cache_misses.values()),
                }
    return state


def tiny_bt() -> bytes:
    """A five-leaf ``.bt`` tree (free and occupied leaves at two depths)."""
    import numpy as np

    from mapyard.octree import OcTree, encode_bt, logodds

    keys = np.array(
        [[32768, 32768, 32768], [32769, 32768, 32768], [32770, 32768, 32768], [32768, 32770, 32768],
         [32768, 32768, 32770]], np.uint16,
    )  # fmt: skip
    values = np.array([logodds(0.97), logodds(0.12), logodds(0.12), logodds(0.97), logodds(0.12)])
    tree = OcTree(
        resolution=0.1,
        keys=keys,
        depths=np.array([16, 16, 15, 15, 15], np.uint8),
        log_odds=values.astype(np.float32),
    )
    return encode_bt(tree)


def run_tiny(data: bytes, out: Path) -> None:
    """Every step on a tiny tree: calls each kernel with the types a real run passes."""
    from mapyard.extraction import project_map, slice_map
    from mapyard.octree import decode_octree

    tree = decode_octree(data)
    slice_map(tree, 0.05).save(out / "warmup_slice.yaml")
    project_map(tree, 0.0, 0.3).save(out / "warmup_project.yaml")


def worker(path: Path, slice_z: float, band: tuple[float, float], out: Path, inner: int) -> None:
    """Time mapyard's steps in this process; print one JSON object like the anchor's."""
    rss_start = status_kb()
    import numba  # noqa: F401  (part of the imports' RSS, as a run pays for it)

    rss_numba = status_kb()
    import mapyard.grid.io  # noqa: F401  (imported lazily by the first save)
    from mapyard.extraction import project_map, slice_map
    from mapyard.octree import read_octree

    rss_imports = status_kb()
    with tempfile.TemporaryDirectory() as tmp:
        run_tiny(tiny_bt(), Path(tmp))
    rss_warm = status_kb()
    kernels_before = kernel_state()

    samples: dict[str, list[float]] = {step: [] for step in STEPS}
    for _ in range(inner):
        t0 = time.perf_counter()
        tree = read_octree(path)
        t1 = time.perf_counter()
        grid_slice = slice_map(tree, slice_z)
        t2 = time.perf_counter()
        grid_project = project_map(tree, *band)
        t3 = time.perf_counter()
        grid_slice.save(out / "mapyard_slice.yaml")
        grid_project.save(out / "mapyard_project.yaml")
        t4 = time.perf_counter()
        for step, seconds in zip(STEPS, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0), strict=True):
            samples[step].append(seconds)
        leaves = tree.num_leaves
        del tree  # free the previous tree outside the timed steps
    kernels_after = kernel_state()
    print(
        json.dumps(
            {
                "file": str(path),
                "repeat": inner,
                "leaves": leaves,
                "grid": {"width": grid_slice.width, "height": grid_slice.height},
                "counts": {
                    "slice": list(grid_slice.counts().values()),
                    "project": list(grid_project.counts().values()),
                },
                "median": {step: statistics.median(v) for step, v in samples.items()},
                "samples": samples,
                "start_rss_kb": rss_start,
                "numba_rss_kb": rss_numba,
                "imports_rss_kb": rss_imports,
                "warm_rss_kb": rss_warm,
                "peak_rss_kb": status_kb("VmHWM:"),
                "getrusage_maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                "write_without_fsync": write_without_fsync(grid_slice, grid_project, out, inner),
                "kernels_after_warmup": kernels_before,
                "compiled_while_timing": [
                    k for k, v in kernels_after.items() if v != kernels_before.get(k)
                ],
            }
        )
    )


def write_without_fsync(grid_slice: Any, grid_project: Any, out: Path, inner: int) -> float:
    """Median time of the write step with plain writes instead of mapyard's temp file + rename."""
    from mapyard.grid.io import encode_pgm, map_yaml, trinary_pixels

    times = []
    for _ in range(inner):
        t0 = time.perf_counter()
        for name, grid in (("slice", grid_slice), ("project", grid_project)):
            (out / f"nofsync_{name}.pgm").write_bytes(encode_pgm(trinary_pixels(grid)))
            (out / f"nofsync_{name}.yaml").write_text(
                map_yaml(f"nofsync_{name}.pgm", grid, "trinary")
            )
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run_mapyard(case: Case, out: Path, inner: int) -> dict[str, Any]:
    cmd = [
        sys.executable, str(Path(__file__).resolve()), "--worker", str(case.path),
        repr(case.slice_z), repr(case.band[0]), repr(case.band[1]), str(out), str(inner),
    ]  # fmt: skip
    return run_json(cmd, "the mapyard worker")


def run_json(cmd: list[str], what: str) -> dict[str, Any]:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        fail(f"{what} failed ({done.returncode}): {' '.join(cmd)}\n{done.stderr}")
    try:
        result: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        fail(f"{what} printed no JSON: {done.stdout!r}\n{done.stderr}")
    result["process_wall"] = wall
    result["ended_at"] = time.time()
    return result


# --- comparing the outputs ----------------------------------------------------------------------


def read_pgm(path: Path) -> tuple[int, int, bytes]:
    """Width, height and pixel bytes of a binary PGM (P5, maxval < 256)."""
    data = path.read_bytes()
    fields: list[bytes] = []
    pos = 0
    while len(fields) < 4:
        while data[pos : pos + 1].isspace():
            pos += 1
        if data[pos : pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while end < len(data) and not data[end : end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    if fields[0] != b"P5" or int(fields[3]) > 255:
        fail(f"{path} is not an 8-bit binary PGM")
    width, height = int(fields[1]), int(fields[2])
    pixels = data[pos + 1 :]
    if len(pixels) != width * height:
        fail(f"{path}: {len(pixels)} pixel bytes for {width}x{height}")
    return width, height, pixels


def compare_maps(out: Path, kind: str) -> dict[str, Any]:
    """Compare ``cpp_<kind>`` with ``mapyard_<kind>``: same size, origin, and every pixel."""
    import numpy as np
    import yaml

    cpp_w, cpp_h, cpp_px = read_pgm(out / f"cpp_{kind}.pgm")
    my_w, my_h, my_px = read_pgm(out / f"mapyard_{kind}.pgm")
    cpp_meta = yaml.safe_load((out / f"cpp_{kind}.yaml").read_text())
    my_meta = yaml.safe_load((out / f"mapyard_{kind}.yaml").read_text())
    problems = []
    if (cpp_w, cpp_h) != (my_w, my_h):
        problems.append(f"size {cpp_w}x{cpp_h} (C++) vs {my_w}x{my_h} (mapyard)")
    else:
        a = np.frombuffer(cpp_px, np.uint8).reshape(cpp_h, cpp_w)
        b = np.frombuffer(my_px, np.uint8).reshape(my_h, my_w)
        rows, cols = np.nonzero(a != b)
        if len(rows):
            first = ", ".join(
                f"(row {r}, col {c}: C++ {a[r, c]}, mapyard {b[r, c]})"
                for r, c in zip(rows[:5], cols[:5], strict=True)
            )
            problems.append(f"{len(rows)} of {a.size} pixels differ, e.g. {first}")
    for key in ("resolution", "origin"):
        x = np.atleast_1d(np.asarray(cpp_meta[key], float))
        y = np.atleast_1d(np.asarray(my_meta[key], float))
        if x.shape != y.shape or np.max(np.abs(x - y)) > ORIGIN_TOLERANCE:
            problems.append(f"{key} {cpp_meta[key]} (C++) vs {my_meta[key]} (mapyard)")
    return {"identical": not problems, "problems": problems, "cells": cpp_w * cpp_h}


# --- the extraction benchmark -------------------------------------------------------------------


def median_of(runs: list[dict[str, Any]], step: str) -> float:
    return float(statistics.median(s for run in runs for s in run["samples"][step]))


def bench_case(case: Case, rounds: int, inner: int) -> dict[str, Any]:
    out = OUT / "extract" / case.name
    out.mkdir(parents=True, exist_ok=True)
    cpp_runs: list[dict[str, Any]] = []
    my_runs: list[dict[str, Any]] = []
    for r in range(rounds):
        order = [("cpp", run_anchor), ("mapyard", run_mapyard)]
        for who, run in order if r % 2 == 0 else order[::-1]:
            result = run(case, out, inner)
            (cpp_runs if who == "cpp" else my_runs).append(result)
        print(f"  {case.name}: round {r + 1}/{rounds} done", file=sys.stderr)
    checks = {kind: compare_maps(out, kind) for kind in ("slice", "project")}
    if cpp_runs[0]["extent"]["snap_error_voxels"] > 1e-6:
        fail(f"{case.name}: OctoMap's metric extent is not on voxel faces: {cpp_runs[0]['extent']}")
    cpp, mine = cpp_runs[-1], my_runs[-1]
    medians = {
        who: {step: median_of(runs, step) for step in STEPS}
        for who, runs in (("cpp", cpp_runs), ("mapyard", my_runs))
    }
    leaves = cpp["leaves"]
    return {
        "name": case.name,
        "path": str(case.path),
        "slice_z": case.slice_z,
        "band": list(case.band),
        "leaves": leaves,
        "nodes": cpp["nodes"],
        "leaves_mapyard": mine["leaves"],
        "grid": cpp["grid"],
        "cells": checks["slice"]["cells"],
        "counts": {"cpp": cpp["counts"], "mapyard": mine["counts"]},
        "extent": cpp["extent"],
        "samples_per_step": rounds * inner,
        "median_s": medians,
        "ratio_cpp_over_mapyard": {
            step: medians["cpp"][step] / medians["mapyard"][step] for step in STEPS
        },
        "ns_per_leaf": {
            who: {step: 1e9 * medians[who][step] / leaves for step in STEPS} for who in medians
        },
        "memory_kb": {  # medians over the rounds
            "cpp": {
                "start": statistics.median(run["start_rss_kb"] for run in cpp_runs),
                "peak": statistics.median(run["peak_rss_kb"] for run in cpp_runs),
            },
            "mapyard": {
                "start": statistics.median(run["start_rss_kb"] for run in my_runs),
                "after_numba": statistics.median(run["numba_rss_kb"] for run in my_runs),
                "after_imports": statistics.median(run["imports_rss_kb"] for run in my_runs),
                "after_warmup": statistics.median(run["warm_rss_kb"] for run in my_runs),
                "peak": statistics.median(run["peak_rss_kb"] for run in my_runs),
            },
            "mapyard_peak_per_round": [run["peak_rss_kb"] for run in my_runs],
        },
        "numba_cache_misses_in_warmup": [
            sum(k["cache_misses"] for k in run["kernels_after_warmup"].values()) for run in my_runs
        ],
        "cpp_bounds_in_slice_s": median_of(cpp_runs, "bounds"),
        "mapyard_write_without_fsync_s": statistics.median(
            run["write_without_fsync"] for run in my_runs
        ),
        "process_wall_s": {
            "cpp": statistics.median(run["process_wall"] for run in cpp_runs),
            "mapyard": statistics.median(run["process_wall"] for run in my_runs),
        },
        "compiled_while_timing": [run["compiled_while_timing"] for run in my_runs],
        "samples_s": {
            "cpp": {step: [s for run in cpp_runs for s in run["samples"][step]] for step in STEPS},
            "mapyard": {
                step: [s for run in my_runs for s in run["samples"][step]] for step in STEPS
            },
        },
        "check": checks,
    }


def auto_heights(path: Path) -> tuple[float, tuple[float, float]]:
    """Slice at the middle of the map's z extent, band over its middle half."""
    info = subprocess.run(
        [str(Path(sys.executable).with_name("mapyard")), "info", str(path), "--json"],
        capture_output=True,
        text=True,
    )
    if info.returncode != 0:
        fail(f"mapyard info {path} failed:\n{info.stderr}")
    data = json.loads(info.stdout)
    lo, hi = data["bbox_min"][2], data["bbox_max"][2]
    span = hi - lo
    return round(lo + 0.5 * span, 3), (round(lo + 0.25 * span, 3), round(lo + 0.75 * span, 3))


def parse_extra(spec: str) -> Case:
    """``FILE`` or ``FILE:Z:ZLO:ZHI``."""
    parts = spec.rsplit(":", 3)
    if len(parts) == 4:
        try:
            z, lo, hi = (float(p) for p in parts[1:])
        except ValueError:
            parts = [spec]
        else:
            return Case(Path(parts[0]), z, (lo, hi))
    path = Path(spec)
    if not path.exists():
        fail(f"--extra {spec}: no such file")
    z, band = auto_heights(path)
    return Case(path, z, band)


def default_cases(extra: list[str]) -> list[Case]:
    cases = [
        Case(DATA / "geb079.bt", 0.5, (0.05, 1.8)),
        # z runs -5.8..0.05 m here and every occupied leaf lies below -2.45 m: heights above that
        # would compare all-free maps only
        Case(DATA / "fr_078_tidyup.bt", -4.5, (-5.0, -3.0)),
    ]
    for case in cases:
        if not case.path.exists():
            fail(f"{case.path} not found (the benchmark needs ../shared/data/octomap)")
    specs = list(extra)
    if LARGE_MAP.exists() and not any(Path(s.rsplit(":", 3)[0]) == LARGE_MAP for s in specs):
        specs.append(str(LARGE_MAP))
    return cases + [parse_extra(s) for s in specs]


# --- CLI start-up -------------------------------------------------------------------------------


def probe_kernels() -> None:
    """Time, in this process: ``import numba``, mapyard's imports, first and second kernel calls."""
    t0 = time.perf_counter()
    import numba  # noqa: F401

    t1 = time.perf_counter()
    import mapyard.extraction
    import mapyard.grid.io
    import mapyard.octree  # noqa: F401

    t2 = time.perf_counter()
    data = tiny_bt()  # numpy only: not a kernel call
    with tempfile.TemporaryDirectory() as tmp:
        t3 = time.perf_counter()
        run_tiny(data, Path(tmp))
        t4 = time.perf_counter()
        run_tiny(data, Path(tmp))
        t5 = time.perf_counter()
    kernels = kernel_state()
    print(
        json.dumps(
            {
                "import_numba": t1 - t0,
                "import_mapyard": t2 - t1,
                "first_call": t4 - t3,
                "second_call": t5 - t4,
                "cache_hits": sum(k["cache_hits"] for k in kernels.values()),
                "cache_misses": sum(k["cache_misses"] for k in kernels.values()),
                "printed_at": time.time(),
            }
        )
    )


def hyperfine_times(hyperfine: str, commands: list[list[str]], runs: int) -> list[list[float]]:
    with tempfile.TemporaryDirectory() as tmp:
        export = Path(tmp) / "h.json"
        subprocess.run(
            [hyperfine, "--runs", str(runs), "--export-json", str(export), "--style", "none",
             "--", *(" ".join(cmd) for cmd in commands)],
            check=True, capture_output=True,
        )  # fmt: skip
        return [r["times"] for r in json.loads(export.read_text())["results"]]


def bench_cli(runs: int) -> dict[str, Any]:
    """Wall times of whole commands, each after one untimed warm-up run.

    With hyperfine installed it times them; else a loop does, taking the commands in turn each
    round so that they share the machine's state. The kernel probe runs in the same rounds.
    """
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        output = Path(tmp) / "x.yaml"
        commands = {
            "mapyard extract geb079 --band 0.05 1.8": [
                str(Path(py).with_name("mapyard")), "extract", str(DATA / "geb079.bt"),
                "--band", "0.05", "1.8", "-o", str(output),
            ],
            "python -c pass": [py, "-c", "pass"],
            "python -c 'import numpy'": [py, "-c", "import numpy"],
            "python -c 'import numba'": [py, "-c", "import numba"],
        }  # fmt: skip
        for cmd in commands.values():
            subprocess.run(cmd, check=True, capture_output=True)
        probe = [py, str(Path(__file__).resolve()), "--probe"]
        probes, records = [], []
        hyperfine = shutil.which("hyperfine")
        times: dict[str, list[float]] = {name: [] for name in commands}
        for _ in range(runs):
            if not hyperfine:
                for name, cmd in commands.items():
                    t0 = time.perf_counter()
                    subprocess.run(cmd, check=True, capture_output=True)
                    times[name].append(time.perf_counter() - t0)
                    if name.startswith("mapyard"):
                        records.append(json.loads(output.with_suffix(".json").read_text()))
            probes.append(run_json(probe, "the kernel probe"))
        if hyperfine:
            measured = hyperfine_times(hyperfine, list(commands.values()), runs)
            times = dict(zip(commands, measured, strict=True))
            records.append(json.loads(output.with_suffix(".json").read_text()))
    results: dict[str, Any] = {
        name: {"times": t, "median": statistics.median(t)} for name, t in times.items()
    }
    results["tool"] = "hyperfine" if hyperfine else "perf_counter loop"
    results["extract_own_seconds"] = statistics.median(r["seconds"] for r in records)
    for p in probes:
        p["exit"] = p["ended_at"] - p["printed_at"]
    results["kernel probe"] = {key: statistics.median(p[key] for p in probes) for key in PROBE_KEYS}
    return results


# --- reporting ----------------------------------------------------------------------------------


def machine_state() -> dict[str, Any]:
    return {
        "cpus": os.cpu_count(),
        "loadavg": list(os.getloadavg()),
        "python": sys.version.split()[0],
        "time": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def report(files: list[dict[str, Any]], cli: dict[str, Any] | None) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(width=max(Console().width, 132))
    if files:
        table = Table(title="Extraction: OctoMap C++ vs mapyard (median wall time, ms)")
        for col in ("map", "step", "OctoMap C++", "mapyard", "C++ / mapyard"):
            table.add_column(col, justify="left" if col in ("map", "step") else "right")
        for f in files:
            for step in STEPS:
                cpp, mine = f["median_s"]["cpp"][step], f["median_s"]["mapyard"][step]
                label = f"{f['name']} ({f['leaves'] / 1e6:.2f} M leaves)" if step == "read" else ""
                table.add_row(
                    label, STEP_NAMES[step], f"{1e3 * cpp:.1f}", f"{1e3 * mine:.1f}",
                    f"{cpp / mine:.2f}",
                                    )  # fmt: skip
            cpp, mine = f["median_s"]["cpp"]["write"], f["mapyard_write_without_fsync_s"]
            table.add_row(
                "", "write, mapyard plain writes", f"{1e3 * cpp:.1f}", f"{1e3 * mine:.1f}",
                f"{cpp / mine:.2f}", end_section=True,
            )  # fmt: skip
        console.print(table)

        mem = Table(title="RSS (MB, median over the rounds)")
        for col in (
            "map", "C++ peak", "C++ peak - start", "mapyard peak", "python + numba",
            "+ mapyard imports", "+ kernels loaded", "peak - imports", "peak - kernels loaded",
        ):  # fmt: skip
            mem.add_column(col, justify="left" if col == "map" else "right", no_wrap=col == "map")
        for f in files:
            c, m = f["memory_kb"]["cpp"], f["memory_kb"]["mapyard"]
            mem.add_row(
                f["name"], *(
                    f"{v / 1024:.1f}" for v in (
                        c["peak"], c["peak"] - c["start"], m["peak"], m["after_numba"],
                        m["after_imports"], m["after_warmup"], m["peak"] - m["after_imports"],
                        m["peak"] - m["after_warmup"],
                    )
                ),
            )  # fmt: skip
        console.print(mem)

        scale = Table(title="Scaling: ns per leaf (median)")
        for col in ("map", "leaves", "cells", "who", "read", "slice + projection", "end to end"):
            scale.add_column(
                col, justify="left" if col in ("map", "who") else "right", no_wrap=col == "map"
            )
        for f in files:
            for who in ("cpp", "mapyard"):
                n = f["ns_per_leaf"][who]
                scale.add_row(
                    f["name"] if who == "cpp" else "", f"{f['leaves']:,}" if who == "cpp" else "",
                    f"{f['cells']:,}" if who == "cpp" else "", "C++" if who == "cpp" else "mapyard",
                    f"{n['read']:.0f}", f"{n['slice'] + n['project']:.0f}", f"{n['total']:.0f}",
                    end_section=who == "mapyard",
                )  # fmt: skip
        console.print(scale)
        for line in scaling_summary(files):
            console.print(line, highlight=False)
        for f in files:
            console.print(
                f"{f['name']}: C++ slice step includes {1e3 * f['cpp_bounds_in_slice_s']:.1f} ms "
                "of getMetricMin/Max (a leaf pass, cached for the projection)",
                highlight=False,
            )
            lo, g = f["grid"]["lo_key"], f["grid"]
            exact = {
                "coordToKey_lo": lo,
                "coordToKey_hi": [lo[0] + g["width"], lo[1] + g["height"]],
            }
            off = {k: (f["extent"][k], v) for k, v in exact.items() if f["extent"][k] != v}
            if off:
                console.print(
                    f"{f['name']}: OctoMap's coordToKey of getMetricMin/Max is off the leaves' "
                    f"extent (got, exact x/y keys): {off}; the anchor snaps them to voxel faces",
                    highlight=False,
                )
            if any(f["numba_cache_misses_in_warmup"]):
                console.print(
                    f"{f['name']}: numba recompiled in the warm-up (sources changed?) in rounds "
                    f"{[i + 1 for i, n in enumerate(f['numba_cache_misses_in_warmup']) if n]}; "
                    "not timed, but their RSS is higher",
                    highlight=False,
                )
            if any(f["compiled_while_timing"]):
                console.print(
                    f"[red]WARNING: numba compiled during timing: {f['compiled_while_timing']}"
                )
        for f in files:
            for kind, check in f["check"].items():
                status = (
                    "identical"
                    if check["identical"]
                    else "DIFFERENT: " + "; ".join(check["problems"])
                )
                console.print(f"{f['name']} {kind}: {check['cells']:,} cells, {status}")
    if cli:
        table = Table(title=f"Command-line start-up (median wall time, ms; {cli['tool']})")
        table.add_column("what")
        table.add_column("median", justify="right")
        table.add_column("min", justify="right")
        table.add_column("runs (ms)")
        for what, r in cli.items():
            if not isinstance(r, dict) or "times" not in r:
                continue
            runs = " ".join(f"{1e3 * t:.0f}" for t in r["times"])
            table.add_row(what, f"{1e3 * r['median']:.0f}", f"{1e3 * min(r['times']):.0f}", runs)
        probe = cli["kernel probe"]
        for key, label in (
            ("import_numba", "  in-process: import numba"),
            ("import_mapyard", "  in-process: import mapyard.octree, .extraction, .grid.io"),
            ("first_call", "  in-process: first kernel calls (cache loads), tiny tree"),
            ("second_call", "  in-process: same calls again"),
            ("exit", "  interpreter exit after the last print"),
            ("process_wall", "  whole probe process"),
        ):
            table.add_row(label, f"{1e3 * probe[key]:.0f}", "", "")
        table.add_row(
            "  numba cache hits / misses in the first calls",
            f"{probe['cache_hits']:.0f} / {probe['cache_misses']:.0f}", "", "",
        )  # fmt: skip
        seconds = cli["extract_own_seconds"]
        table.add_row(
            "  mapyard extract's own 'seconds' (read to saved)", f"{1e3 * seconds:.0f}", "", ""
        )
        console.print(table)


def scaling_summary(files: list[dict[str, Any]]) -> list[str]:
    """Spread of the time per leaf over the maps: max/min near 1 means linear in the leaves."""
    if len(files) < 2:
        return []
    leaves = [f["leaves"] for f in files]
    lines = [f"time per leaf over {min(leaves):,}..{max(leaves):,} leaves (max/min; 1 = linear):"]
    for who, label in (("cpp", "C++"), ("mapyard", "mapyard")):
        parts = []
        for name, steps in (
            ("read", ("read",)), ("slice + projection", ("slice", "project")),
            ("end to end", ("total",)),
        ):  # fmt: skip
            per_leaf = [sum(f["ns_per_leaf"][who][s] for s in steps) for f in files]
            parts.append(
                f"{name} {min(per_leaf):.0f}..{max(per_leaf):.0f} ns "
                f"({max(per_leaf) / min(per_leaf):.2f})"
            )
        lines.append(f"  {label}: " + ", ".join(parts))
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5, help="alternating runs per map (>= 1)")
    parser.add_argument("--inner", type=int, default=3, help="repetitions inside each process")
    parser.add_argument(
        "--extra", action="append", default=[], metavar="FILE[:Z:ZLO:ZHI]",
        help="another .bt map (heights default to the middle of its z extent)",
    )  # fmt: skip
    parser.add_argument("--cli", action="store_true", help="only the command-line start-up part")
    parser.add_argument("--no-cli", action="store_true", help="skip the command-line part")
    parser.add_argument("--cli-runs", type=int, default=5)
    parser.add_argument(
        "--json", type=Path, help="summary file (default bench/out/extract.json, with --cli "
        "bench/out/extract_cli.json)",
    )  # fmt: skip
    parser.add_argument("--worker", nargs=6, help=argparse.SUPPRESS)
    parser.add_argument("--probe", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        path, z, lo, hi, out, inner = args.worker
        worker(Path(path), float(z), (float(lo), float(hi)), Path(out), int(inner))
        return 0
    if args.probe:
        probe_kernels()
        return 0
    if args.rounds < 1 or args.inner < 1 or args.cli_runs < 1:
        fail("--rounds, --inner and --cli-runs must be >= 1")

    summary: dict[str, Any] = {"machine_before": machine_state()}
    files: list[dict[str, Any]] = []
    if not args.cli:
        build_anchor()
        cases = default_cases(args.extra)
        summary["settings"] = {"rounds": args.rounds, "inner": args.inner}
        for case in cases:
            print(f"{case.name}: slice {case.slice_z} m, band {case.band} m", file=sys.stderr)
            files.append(bench_case(case, args.rounds, args.inner))
        summary["files"] = files
    cli = None if args.no_cli else bench_cli(args.cli_runs)
    summary["cli"] = cli
    summary["machine_after"] = machine_state()
    path = args.json or OUT / ("extract_cli.json" if args.cli else "extract.json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2))
    report(files, cli)
    print(f"summary: {path}")
    mismatched = [
        f"{f['name']} {kind}" for f in files for kind, c in f["check"].items() if not c["identical"]
    ]
    if mismatched:
        fail("the C++ and mapyard maps differ: " + ", ".join(mismatched))
    return 0


if __name__ == "__main__":
    sys.exit(main())
