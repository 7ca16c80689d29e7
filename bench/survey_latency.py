"""Survey accuracy with the simulator's 72 ms scan latency, not compensated and compensated.

The simulator stamps every scan 72 ms late (the delay the thesis measured). The survey looks up
the robot's true trajectory at the scan stamps as they are (uncompensated) or shifted back by the
latency (compensated, ``offset_s = -0.072``). Prints the median and p90 of the relative area error
per scenario over seeds 1..N.

    .venv/bin/python bench/survey_latency.py [--seeds 10] [SCENARIO ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import yaml

from mapyard.formats.survey_runs import chunks, feed, simulate, truth_of
from mapyard.sim import load_scenario
from mapyard.survey.config import SurveyConfig
from mapyard.survey.evaluate import evaluate
from mapyard.survey.pipeline import Survey
from mapyard.survey.poses import TrajectoryPoses

LATENCY = 0.072
ROOT = Path(__file__).resolve().parents[1]


def errors(name: str, seeds: int) -> dict[str, list[float]]:
    doc = yaml.safe_load((ROOT / "scenarios" / f"{name}.yaml").read_text())
    doc.setdefault("lidar", {})["latency"] = LATENCY
    scenario = load_scenario(doc)
    out: dict[str, list[float]] = {"uncompensated": [], "compensated": [], "missed": []}
    for seed in range(1, seeds + 1):
        record = simulate(scenario, seed, None)
        truth = truth_of(scenario, record.mount)
        for label, offset in (("uncompensated", 0.0), ("compensated", -LATENCY)):
            survey = Survey.from_config(SurveyConfig(), record.grid)
            poses = TrajectoryPoses(record.ground_truth, offset_s=offset)
            feed(survey, chunks(record.scans), poses, record.mount, None)
            run = evaluate(survey.areas(), truth, at_time=float(record.scans.stamps[-1]))
            for obj in run.objects:
                if obj.detected:
                    out[label].append(abs(obj.area_error))
                else:
                    out["missed"].append(seed)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", default=["thesis_box", "thesis_cylinder"])
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    for name in args.scenarios:
        result = errors(name, args.seeds)
        for label in ("uncompensated", "compensated"):
            e = np.array(result[label])
            print(
                f"{name:16s} {label:14s} |area error| median {100 * np.median(e):.1f} % "
                f"p90 {100 * np.percentile(e, 90):.1f} %  ({len(e)} objects, "
                f"{len(result['missed'])} missed)"
            )


if __name__ == "__main__":
    main()
