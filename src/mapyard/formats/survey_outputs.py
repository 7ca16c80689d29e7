"""Files of a survey: report JSON, areas CSV and GeoJSON, an annotated PNG, the resolved config.

The survey core returns values; this module turns them into files (atomically: a temporary file
renamed into place). GeoJSON coordinates are **metres in the map frame** (REP 103: x right, y up
on the map), not WGS 84 longitude/latitude as RFC 7946 assumes; the file says so in ``crs``,
``frame_id``, ``units`` and ``description``. Outlines are closed, counter-clockwise rings.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from mapyard.grid.occupancy import OccupancyGrid
from mapyard.survey.pipeline import Area
from mapyard.survey.report import area_dict

CSV_FIELDS = (
    "id",
    "status",
    "shape",
    "area_m2",
    "fit_area_m2",
    "thesis_area_m2",
    "cells_area_m2",
    "centroid_x",
    "centroid_y",
    "box_center_x",
    "box_center_y",
    "box_length",
    "box_width",
    "box_yaw",
    "sides_seen",
    "confidence",
    "depth_known",
    "first_seen",
    "last_seen",
    "confirmed_at",
    "ended_at",
    "end_reason",
    "cells",
    "points",
    "assumption",
)
GEOJSON_NOTE = (
    "Coordinates are metres in the robot's map frame (REP 103/105: x right, y up on the map), "
    "not WGS 84 longitude/latitude as RFC 7946 assumes."
)
COLOURS = (
    (230, 25, 75),
    (60, 140, 60),
    (0, 110, 200),
    (245, 130, 48),
    (145, 30, 180),
    (70, 160, 160),
    (200, 50, 200),
    (128, 128, 0),
)
MAX_IMAGE_SIDE = 1600


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder."""
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def areas_csv(areas: Sequence[Area]) -> str:
    """One CSV row per area (metres, m², seconds, radians)."""
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for a in areas:
        d, m = area_dict(a), a.measurement
        writer.writerow(
            {
                **{k: d[k] for k in CSV_FIELDS if k in d},
                "centroid_x": round(float(m.centroid[0]), 4),
                "centroid_y": round(float(m.centroid[1]), 4),
                "box_center_x": round(float(m.box.center[0]), 4),
                "box_center_y": round(float(m.box.center[1]), 4),
                "box_length": round(float(m.box.size[0]), 4),
                "box_width": round(float(m.box.size[1]), 4),
                "box_yaw": round(m.box.yaw, 5),
            }
        )
    return out.getvalue()


def areas_geojson(areas: Sequence[Area]) -> dict[str, Any]:
    """A FeatureCollection of the areas' outlines in map-frame metres (see the module docs)."""
    features = []
    for a in areas:
        ring = a.measurement.outline.round(4).tolist()
        if ring and ring[0] != ring[-1]:
            ring.append(ring[0])
        props = area_dict(a)
        props.pop("outline")
        features.append(
            {
                "type": "Feature",
                "id": a.id,
                "geometry": {"type": "Polygon", "coordinates": [ring]},
                "properties": props,
            }
        )
    return {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": "mapyard:map-frame-metres"}},
        "frame_id": "map",
        "units": "m",
        "description": GEOJSON_NOTE,
        "features": features,
    }


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow without FreeType
        return ImageFont.load_default()


def render_png(
    base_map: OccupancyGrid,
    areas: Sequence[Area],
    path: NDArray[np.float64],
    *,
    ended: Sequence[Area] = (),
    title: str = "",
) -> Image.Image:
    """The base map (free white, occupied black, unknown grey) with the robot's path (blue), the
    areas' outlines with ``#id`` and m² (coloured), ended areas dashed grey, and a scale bar.

    Args:
        base_map: the map (yaw 0); path: (K, >= 3) rows ``t, x, y, ...`` in the map frame.
    """
    h, w = base_map.data.shape
    scale = max(1, min(8, MAX_IMAGE_SIDE // max(h, w, 1)))
    grey = np.full(base_map.data.shape, 205, np.uint8)
    grey[(base_map.data >= 0) & (base_map.data < 25)] = 254
    grey[base_map.data >= 65] = 0
    img = (
        Image.fromarray(grey[::-1])
        .convert("RGB")
        .resize((w * scale, h * scale), Image.Resampling.NEAREST)
    )
    draw = ImageDraw.Draw(img)
    ox, oy, res = base_map.origin[0], base_map.origin[1], base_map.resolution

    def px(xy: NDArray[np.float64]) -> list[tuple[float, float]]:
        u = (xy[:, 0] - ox) / res * scale
        v = (h - (xy[:, 1] - oy) / res) * scale
        return list(zip(u.tolist(), v.tolist(), strict=True))

    if len(path) > 1:
        draw.line(px(np.asarray(path)[:, 1:3]), fill=(40, 90, 220), width=max(1, scale // 2))
    for a in ended:
        draw.polygon(px(a.measurement.outline), outline=(150, 150, 150))
    font = _font(max(10, 3 * scale + 2))
    for i, a in enumerate(areas):
        colour = COLOURS[i % len(COLOURS)]
        draw.polygon(px(a.measurement.outline), outline=colour, width=max(1, scale // 2))
        outline = px(a.measurement.outline)
        u = 0.5 * (min(p[0] for p in outline) + max(p[0] for p in outline))
        v = max(p[1] for p in outline) + 2  # just below the outline
        label = f"#{a.id} {a.measurement.area:.3f} m2"
        draw.text((u, v), label, fill=colour, font=font, anchor="ma")
    _legend(draw, img.size, scale, res, font, title)
    return img


def _legend(
    draw: ImageDraw.ImageDraw, size: tuple[int, int], scale: int, res: float, font: Any, title: str
) -> None:
    bar_m = 1.0 if size[0] / scale * res > 4 else 0.5
    x0, y0 = 16, size[1] - 20
    x1 = x0 + bar_m / res * scale
    draw.rectangle([(x0 - 6, y0 - 24), (x1 + 6, y0 + 6)], fill=(255, 255, 255))
    draw.line([(x0, y0), (x1, y0)], fill=(0, 0, 0), width=3)
    draw.text((x0, y0 - 6), f"{bar_m:g} m", fill=(0, 0, 0), font=font, anchor="ld")
    if title:
        box = draw.textbbox((10, 6), title, font=font)
        draw.rectangle([(box[0] - 4, box[1] - 3), (box[2] + 4, box[3] + 3)], fill=(255, 255, 255))
        draw.text((10, 6), title, fill=(0, 0, 0), font=font)


def write_survey(
    out_dir: str | Path,
    report: dict[str, Any],
    areas: Sequence[Area],
    history: Sequence[Area],
    base_map: OccupancyGrid,
    path: NDArray[np.float64],
    *,
    title: str = "",
) -> dict[str, Path]:
    """Write ``report.json``, ``areas.csv``, ``areas.geojson``, ``survey.png`` and
    ``config.yaml`` (the resolved settings) into ``out_dir`` (created if needed).

    Returns:
        The written files by kind.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "report": out / "report.json",
        "csv": out / "areas.csv",
        "geojson": out / "areas.geojson",
        "png": out / "survey.png",
        "config": out / "config.yaml",
    }
    every = [*areas, *history]
    atomic_write(files["report"], json.dumps(report, indent=2).encode())
    atomic_write(files["csv"], areas_csv(every).encode())
    atomic_write(files["geojson"], json.dumps(areas_geojson(every), indent=1).encode())
    buffer = io.BytesIO()
    render_png(base_map, areas, path, ended=history, title=title).save(buffer, format="PNG")
    atomic_write(files["png"], buffer.getvalue())
    config = yaml.safe_dump(report.get("config", {}), sort_keys=False)
    atomic_write(files["config"], config.encode())
    return files
