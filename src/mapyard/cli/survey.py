"""Bodies of ``mapyard survey`` and ``mapyard eval-survey``.

The runs themselves (simulate, feed poses, evaluate) live in ``mapyard.formats.survey_runs``;
here are the progress bars, the files and the exit codes.

``mapyard survey --map BASE.yaml --log LOG [--poses reference|odometry] -o OUT/`` surveys a
recorded log against a map; ``mapyard survey --scenario SCENARIO.yaml -o OUT/`` simulates the
scenario and surveys the run (its report then also holds the comparison with ground truth).
``mapyard eval-survey SCENARIO.yaml... --seeds 1-20 [--path-offset DX,DY]...`` repeats that over
seeds and robot paths and reports the median and 90th percentile of the errors. Exit codes: 0
success, 1 unusable input (map, log, scenario, settings), 2 the outputs could not be written.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pydantic
import yaml
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from mapyard.cli.sim import read_scenario
from mapyard.errors import MapyardError, ParameterError
from mapyard.formats.survey_outputs import atomic_write, write_survey
from mapyard.formats.survey_runs import (
    eval_runs,
    feed,
    log_batches,
    log_poses,
    survey_scenario,
    truth_of,
)
from mapyard.grid.io import read_map
from mapyard.survey.config import SurveyConfig
from mapyard.survey.evaluate import evaluate, summarize
from mapyard.survey.pipeline import Survey

MAX_TEXT = 1 << 22


def load_config(path: Path | None, zones: Path | None = None) -> SurveyConfig:
    """The survey settings of a YAML file (defaults without one), with the zones of ``zones``."""
    doc: dict[str, Any] = {}
    try:
        if path is not None:
            doc = yaml.safe_load(path.read_text(encoding="utf-8")[:MAX_TEXT]) or {}
        if zones is not None:
            zdoc = yaml.safe_load(zones.read_text(encoding="utf-8")[:MAX_TEXT]) or {}
            doc["zones"] = zdoc.get("zones", zdoc) if isinstance(zdoc, dict) else zdoc
        return SurveyConfig.model_validate(doc)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ParameterError(f"cannot read the survey settings: {exc}") from exc
    except pydantic.ValidationError as exc:
        lines = [f"  {'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors()[:10]]
        raise ParameterError("invalid survey settings:\n" + "\n".join(lines)) from exc


def _bar(console: Console, label: str) -> Progress:
    columns = (TextColumn(label), BarColumn(), TextColumn("{task.fields[note]}"))
    return Progress(*columns, TimeElapsedColumn(), console=console, transient=True)


def survey_command(
    *,
    out_dir: Path,
    map_path: Path | None = None,
    log_path: Path | None = None,
    scenario_path: Path | None = None,
    poses: str | None = None,
    topics: dict[str, str | None] | None = None,
    start: tuple[float, float, float] | None = None,
    frame_to_map: tuple[float, float, float] = (0.0, 0.0, 0.0),
    time_offset: float = 0.0,
    config_path: Path | None = None,
    zones_path: Path | None = None,
    seed: int | None = None,
    duration: float | None = None,
    console: Console | None = None,
) -> int:
    """Survey a log against a map, or a simulated scenario; write the outputs into ``out_dir``."""
    out, err = console or Console(stderr=True), Console(stderr=True)
    if (scenario_path is None) == (log_path is None) or (log_path is not None and map_path is None):
        err.print("[red]error:[/] give --scenario, or --map with --log")
        return 1
    try:
        config = load_config(config_path, zones_path)
        wall = time.perf_counter()
        if scenario_path is not None:
            survey, report, title = _survey_scenario(
                scenario_path, config, seed, poses or "ground-truth", duration, out
            )
        elif map_path is not None and log_path is not None:
            survey, report, title = _survey_log(
                map_path,
                log_path,
                config,
                poses or "reference",
                topics or {},
                start,
                frame_to_map,
                time_offset,
                out,
            )
        wall = time.perf_counter() - wall
    except (MapyardError, OSError) as exc:
        err.print(f"[red]error:[/] {escape(str(exc))}")
        return 1
    return _write(out, err, out_dir, survey, report, title, wall)


def _survey_scenario(
    path: Path,
    config: SurveyConfig,
    seed: int | None,
    poses: str,
    duration: float | None,
    console: Console,
) -> tuple[Survey, dict[str, Any], str]:
    """Simulate and survey with progress bars; the report compares with the ground truth."""
    scenario = read_scenario(path)
    total = scenario.config.duration if duration is None else duration
    with _bar(console, "simulating, surveying") as bar:
        sim = bar.add_task("sim", total=total, note="")
        scans = bar.add_task("survey", total=total * scenario.config.lidar.rate_hz, note="")
        survey, record, source = survey_scenario(
            scenario,
            config,
            seed=seed,
            poses=poses,
            duration=duration,
            on_time=lambda t: bar.update(sim, completed=t),
            on_scans=lambda n: bar.advance(scans, n),
        )
    report = survey.report(source=source.name)
    truth = truth_of(scenario, record.mount)
    report["evaluation"] = evaluate(
        survey.areas(), truth, at_time=float(record.scans.stamps[-1])
    ).to_dict()
    return survey, report, scenario.config.name


def _survey_log(
    map_path: Path,
    log_path: Path,
    config: SurveyConfig,
    poses: str,
    topics: dict[str, str | None],
    start: tuple[float, float, float] | None,
    frame_to_map: tuple[float, float, float],
    offset: float,
    console: Console,
) -> tuple[Survey, dict[str, Any], str]:
    from mapyard.formats.log import open_log

    base = read_map(map_path)
    survey = Survey.from_config(config, base)
    notes: list[str] = []
    with open_log(log_path, **topics) as log:
        source = log_poses(log, poses, start, frame_to_map, offset)
        total = log.info().scan_count
        with _bar(console, "surveying") as bar:
            task = bar.add_task("survey", total=total or None, note="")
            skipped = feed(
                survey, log_batches(log, notes), source, log.mount, lambda n: bar.advance(task, n)
            )
        notes += list(log.notes)
    report = survey.report(source=source.name)
    report["log"] = {"path": str(log_path), "scans_without_pose": skipped, "notes": notes[:50]}
    return survey, report, log_path.name


def _write(
    out: Console,
    err: Console,
    out_dir: Path,
    survey: Survey,
    report: dict[str, Any],
    title: str,
    wall: float,
) -> int:
    span = survey.span
    seconds = 0.0 if span is None else span[1] - span[0]
    report["wall_time_s"] = round(wall, 3)
    try:
        files = write_survey(
            out_dir,
            report,
            survey.areas(),
            survey.history(),
            survey.base_map,
            survey.path,
            title=title,
        )
    except OSError as exc:
        err.print(f"[red]error:[/] cannot write {escape(str(out_dir))}: {escape(str(exc))}")
        return 2
    out.print(
        f"{escape(title)}: {survey.grid.num_scans} scans ({seconds:.1f} s), "
        f"{len(report['areas'])} areas, {report['total_occupied_m2']:.3f} m² occupied, "
        f"{len(report['history'])} ended; wrote {escape(str(files['report'].parent))}/",
        highlight=False,
    )
    return 0


def parse_seeds(text: str) -> list[int]:
    """``1-20``, ``3,5,8`` or a mix (``1-5,9``)."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            lo, _, hi = part.strip().partition("-")
            seeds += list(range(int(lo), int(hi) + 1)) if hi else [int(lo)]
    except ValueError as exc:
        raise ParameterError(f"--seeds must look like 1-20 or 1,2,5, got {text!r}") from exc
    if not seeds or len(seeds) > 10_000:
        raise ParameterError(f"--seeds gives {len(seeds)} seeds; give 1 to 10000")
    return seeds


def eval_survey_command(
    scenario_paths: list[Path],
    *,
    seeds: str,
    offsets: list[str],
    config_path: Path | None = None,
    out_path: Path | None = None,
    poses: str = "ground-truth",
    console: Console | None = None,
) -> int:
    """Repeat simulate-and-survey over seeds and paths; print and write the accuracy summary."""
    out, err = console or Console(width=120), Console(stderr=True)
    try:
        config = load_config(config_path)
        seed_list = parse_seeds(seeds)
        shifts = [_offset(o) for o in offsets] or [(0.0, 0.0)]
        scenarios = [read_scenario(p) for p in scenario_paths]
    except MapyardError as exc:
        err.print(f"[red]error:[/] {escape(str(exc))}")
        return 1
    doc: dict[str, Any] = {
        "seeds": seed_list,
        "path_offsets": shifts,
        "poses": poses,
        "estimator": config.measure.estimator,
        "scenarios": {},
    }
    with _bar(out, "evaluating") as bar:
        task = bar.add_task("eval", total=len(scenarios) * len(seed_list) * len(shifts), note="")
        for scenario in scenarios:
            runs = eval_runs(
                scenario, config, seed_list, shifts, poses, lambda n: bar.advance(task, n)
            )
            summary = summarize([r for _, _, r in runs])
            summary["runs_detail"] = [
                {"seed": s, "offset": list(o), **r.to_dict()} for s, o, r in runs
            ]
            doc["scenarios"][scenario.config.name] = summary
    out.print(_table(doc))
    if out_path is not None:
        try:
            atomic_write(out_path, json.dumps(doc, indent=1).encode())
        except OSError as exc:
            err.print(f"[red]error:[/] cannot write {escape(str(out_path))}: {escape(str(exc))}")
            return 2
    return 0


def _offset(text: str) -> tuple[float, float]:
    try:
        dx, dy = (float(v) for v in text.split(","))
    except ValueError as exc:
        raise ParameterError(f"--path-offset must be DX,DY in metres, got {text!r}") from exc
    return (dx, dy)


def _pct(stats: dict[str, Any]) -> str:
    if stats["median"] is None:
        return "-"
    return f"{100 * stats['median']:.1f} / {100 * stats['p90']:.1f}"


def _table(doc: dict[str, Any]) -> Table:
    table = Table(title="survey accuracy: |area error| median / p90 (%)")
    for col in ("scenario", "object", "true m²", "found", "ours", "thesis", "cells", "centroid cm"):
        table.add_column(col)
    for name, s in doc["scenarios"].items():
        for key, o in s["objects"].items():
            c = o["centroid_error_m"]
            table.add_row(
                name,
                key,
                f"{o['true_area_m2']:.3f}",
                f"{o['detection_rate']:.2f}",
                _pct(o["abs_area_error"]),
                _pct(o["abs_thesis_error"]),
                _pct(o["abs_cells_error"]),
                "-" if c["median"] is None else f"{100 * c['median']:.1f}",
            )
        if len(s["objects"]) > 1:
            table.add_row(
                name,
                "total",
                "",
                "",
                _pct(s["abs_total_error"]),
                _pct(s["abs_total_thesis_error"]),
                "",
                "",
            )
        table.add_row(
            name,
            "precision / recall",
            "",
            "",
            f"{s['precision']:.3f} / {s['recall']:.3f}",
            "",
            "",
            "",
        )
    return table
