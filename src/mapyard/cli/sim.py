"""Body of ``mapyard sim SCENARIO.yaml [--drive PATH|teleop] --record RUN.mcap``.

Reads the scenario (and, for ``map.kind: file``, its map_server map beside it), runs the simulator
with a progress bar, writes the run as MCAP or a ROS1 bag (by the suffix: ``.mcap``, ``.bag``)
and ``ground_truth.json`` beside it: every object's outline, area and presence times, the
agents' paths and the resolved scenario (seed and drive included), so the run can be repeated.

``--drive PATH`` is a YAML file ``{drive: {kind: waypoints | commands, ...}}`` (the schema of a
scenario's ``drive`` section); ``--drive teleop`` drives with the keyboard in real time (i/,
forward/back, j/l turn, u/o/m/. arcs, k stop, q quit), like teleop_twist_keyboard. Exit codes:
0 success, 1 an unusable scenario or drive file, 2 the output could not be written.
"""

from __future__ import annotations

import json
import os
import queue
import select
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from mapyard.errors import MapFormatError, ParameterError
from mapyard.grid.io import read_map
from mapyard.sim.config import ScenarioConfig, ScenarioError
from mapyard.sim.drive import Drive, Teleop, drive_from_config
from mapyard.sim.scenario import Scenario, load_drive, load_scenario, parse_scenario
from mapyard.sim.simulator import SimRecord, Simulator

MAX_TEXT_BYTES = 1 << 24
FORMATS = {".mcap": "mcap", ".bag": "bag"}
TELEOP_SPEED, TELEOP_TURN = 0.3, 1.0  # m/s, rad/s
TELEOP_KEYS = {
    "i": (1, 0), ",": (-1, 0), "j": (0, 1), "l": (0, -1), "k": (0, 0),
    "u": (1, 1), "o": (1, -1), "m": (-1, -1), ".": (-1, 1),
}  # fmt: skip
KeySource = Callable[[float], str | None]


def _read_text(path: Path, what: str) -> str:
    try:
        if path.stat().st_size > MAX_TEXT_BYTES:
            raise ScenarioError(f"{what} {path} is larger than {MAX_TEXT_BYTES} bytes")
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read {what} {path}: {exc}") from exc


def read_scenario(path: Path) -> Scenario:
    """The scenario of a YAML file, with its map read when ``map.kind`` is ``file``."""
    config = parse_scenario(_read_text(path, "scenario"))
    if config.map.kind != "file" or config.map.file is None:
        return load_scenario(config)
    map_path = Path(config.map.file)
    if not map_path.is_absolute():
        map_path = path.parent / map_path
    return load_scenario(config, base_map=read_map(map_path))


def _drive(spec: str, config: ScenarioConfig, keys: KeySource | None) -> tuple[Drive, bool]:
    """The drive of ``--drive`` and whether it runs in real time."""
    robot = config.robot
    if spec == "teleop":
        return Teleop(_KeyQueue(keys or _TerminalKeys()), timeout=0.5), True
    drive = load_drive(_read_text(Path(spec), "drive file"))
    return drive_from_config(drive, start=robot.start, max_w=robot.max_w), False


class _KeyQueue(queue.Queue[tuple[float, float]]):
    """Twists from key presses, polled by the simulator's ``Teleop`` each tick."""

    def __init__(self, keys: KeySource) -> None:
        super().__init__()
        self.keys, self.quit = keys, False

    def poll(self, timeout: float) -> None:
        key = self.keys(timeout)
        if key == "q":
            self.quit = True
        elif key in TELEOP_KEYS:
            forward, turn = TELEOP_KEYS[key]
            self.put((forward * TELEOP_SPEED, turn * TELEOP_TURN))


class _TerminalKeys:
    """Single key presses from the terminal, in cbreak mode from the first read to ``close``."""

    def __init__(self) -> None:
        if not sys.stdin.isatty():
            raise ScenarioError("--drive teleop needs an interactive terminal")
        self._saved: list[Any] | None = None

    def __call__(self, timeout: float) -> str | None:
        import termios
        import tty

        if self._saved is None:
            self._saved = termios.tcgetattr(sys.stdin.fileno())
            tty.setcbreak(sys.stdin.fileno())
        ready, _, _ = select.select([sys.stdin], [], [], max(0.0, timeout))
        return sys.stdin.read(1) if ready else None

    def close(self) -> None:
        import termios

        if self._saved is not None:
            termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, self._saved)
            self._saved = None


def _run(sim: Simulator, duration: float, realtime: bool, console: Console) -> None:
    """Step the simulator to ``duration`` with a progress bar; teleop runs paced at real time."""
    step = max(sim.tick, round((0.05 if realtime else 1.0) / sim.tick) * sim.tick)
    keys = sim.drive.source if isinstance(sim.drive, Teleop) else None
    columns = (TextColumn("simulating"), BarColumn(), TextColumn("{task.fields[t]}"))
    try:
        with Progress(*columns, TimeElapsedColumn(), console=console, transient=True) as bar:
            task = bar.add_task("sim", total=duration, t="")
            start = time.monotonic()
            while sim.time < duration - 1e-9:
                sim.step(max(1, round(min(step, duration - sim.time) / sim.tick)) * sim.tick)
                bar.update(task, completed=sim.time, t=f"{sim.time:.1f} / {duration:.1f} s")
                if isinstance(keys, _KeyQueue):
                    keys.poll(max(0.0, start + sim.time - time.monotonic()))
                    if keys.quit:
                        break
    finally:
        close = getattr(keys.keys, "close", None) if isinstance(keys, _KeyQueue) else None
        if close is not None:
            close()


def write_recording(path: Path, record: SimRecord, *, overwrite: bool = False) -> dict[str, int]:
    """Write the run with ``mapyard.formats.writer.write_run`` (MCAP or ROS1 bag by suffix)."""
    from mapyard.formats.writer import write_run

    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ParameterError(f"--record must end in .mcap or .bag, got {path.name!r}")
    return write_run(
        path,
        record.laser_scans(),
        record.odometry,
        mount=record.mount,
        ground_truth=record.ground_truth,
        grid=record.grid,
        format="mcap" if fmt == "mcap" else "bag",
        overwrite=overwrite,
    )


def _write_json(path: Path, doc: dict[str, Any]) -> None:
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            json.dump(doc, stream, indent=2)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _truth(
    scenario: Scenario, sim: Simulator, seed: int | None, drive: str | None
) -> dict[str, Any]:
    doc = scenario.ground_truth_dict()
    doc["seed"] = scenario.config.seed if seed is None else seed
    doc["drive"] = drive
    doc["duration"] = sim.time
    doc["tick"] = sim.tick
    return doc


def _prepare(
    path: Path, drive: str | None, duration: float | None, seed: int | None, keys: KeySource | None
) -> tuple[Scenario, Simulator, float, bool]:
    """The scenario, its simulator, the run's length and whether it runs in real time."""
    scenario = read_scenario(path)
    cfg = scenario.config
    robot_drive, realtime = _drive(drive, cfg, keys) if drive else (None, False)
    sim = Simulator.from_scenario(scenario, rng=seed, drive=robot_drive)
    total = cfg.duration if duration is None else float(duration)
    if not 0 < total <= 86_400:
        raise ScenarioError(f"duration must lie in (0, 86400] s, got {total}")
    return scenario, sim, total, realtime


def sim_command(
    scenario_path: Path,
    drive: str | None,
    record_path: Path,
    duration: float | None,
    seed: int | None,
    *,
    overwrite: bool = False,
    console: Console | None = None,
    keys: KeySource | None = None,
) -> int:
    """Simulate a scenario and write the run and ``ground_truth.json`` beside it."""
    out, err = console or Console(stderr=True), Console(stderr=True)
    record_path = Path(record_path)
    if record_path.suffix.lower() not in FORMATS:
        err.print(
            f"[red]error:[/] --record must end in .mcap or .bag, got {escape(str(record_path))}"
        )
        return 2
    try:
        scenario, sim, total, realtime = _prepare(Path(scenario_path), drive, duration, seed, keys)
    except (ScenarioError, MapFormatError, ParameterError) as exc:
        err.print(f"[red]error:[/] {escape(str(exc))}")
        return 1
    wall = time.perf_counter()
    _run(sim, total, realtime, out)
    wall = time.perf_counter() - wall
    record = sim.record()
    try:
        counts = write_recording(record_path, record, overwrite=overwrite)
        truth_path = record_path.with_name("ground_truth.json")
        _write_json(truth_path, _truth(scenario, sim, seed, drive))
    except (OSError, ParameterError) as exc:
        err.print(f"[red]error:[/] cannot write {escape(str(record_path))}: {escape(str(exc))}")
        return 2
    speed = sim.time / wall if wall > 0 else float("inf")
    out.print(
        f"{escape(scenario.config.name)}: {sim.time:.1f} s simulated in {wall:.1f} s "
        f"({speed:.0f}x real time), {len(record.scans)} scans, "
        f"{len(record.odometry)} odometry samples; wrote "
        f"{escape(str(record_path))} ({sum(counts.values())} messages) and "
        f"{escape(str(truth_path))}",
        highlight=False,
    )
    return 0
