"""map_server codec: YAML + PGM/PNG in, out, with map_server's modes (trinary, scale, raw).

Writing follows ROS map_saver: free 254, occupied 0, unknown 205, row 0 of the image = highest y.
The YAML says ``free_thresh: 0.196`` so that 205 reloads as unknown (nav2's default 0.25 would
read it as free). Scale maps are written as PNG with an alpha channel, because map_server's scale
mode can only express "unknown" through transparency.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from PIL import Image

from mapyard.errors import MapFormatError, ParameterError
from mapyard.fileio import atomic_write
from mapyard.grid.occupancy import OccupancyGrid

FREE_PIXEL, OCCUPIED_PIXEL, UNKNOWN_PIXEL = 254, 0, 205
OCCUPIED_THRESH, FREE_THRESH = 0.65, 0.196
MODES = ("trinary", "scale", "raw")
MAX_PIXELS = 1 << 28
MAX_YAML_BYTES = 1 << 16


def trinary_pixels(grid: OccupancyGrid) -> NDArray[np.uint8]:
    """(H, W) uint8 image rows top-down (row 0 = highest y), map_saver's trinary colours."""
    d = grid.data[::-1]
    img = np.full(d.shape, UNKNOWN_PIXEL, np.uint8)
    img[(d >= 0) & (d <= int(FREE_THRESH * 100))] = FREE_PIXEL
    img[d >= int(OCCUPIED_THRESH * 100)] = OCCUPIED_PIXEL
    return img


def encode_pgm(pixels: NDArray[np.uint8]) -> bytes:
    """Binary PGM (P5) bytes of an (H, W) uint8 image."""
    h, w = pixels.shape
    return (
        f"P5\n# CREATOR: mapyard\n{w} {h}\n255\n".encode() + np.ascontiguousarray(pixels).tobytes()
    )


def encode_png(pixels: NDArray[np.uint8], alpha: NDArray[np.uint8] | None = None) -> bytes:
    """PNG bytes of an (H, W) uint8 image, grey or grey + alpha."""
    import io

    if alpha is None:
        image = Image.fromarray(np.ascontiguousarray(pixels), mode="L")
    else:
        image = Image.fromarray(np.ascontiguousarray(np.stack([pixels, alpha], axis=-1)), mode="LA")
    out = io.BytesIO()
    image.save(out, format="PNG", compress_level=6)
    return out.getvalue()


def scale_pixels(grid: OccupancyGrid) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
    """Grey + alpha for scale mode: grey = 255 * (1 - p), alpha 0 where unknown."""
    d = grid.data[::-1]
    p = np.clip(d, 0, 100).astype(np.float64) / 100.0
    grey = np.round(255.0 * (1.0 - p)).astype(np.uint8)
    alpha = np.where(d < 0, 0, 255).astype(np.uint8)
    grey[d < 0] = UNKNOWN_PIXEL
    return grey, alpha


def map_yaml(image: str, grid: OccupancyGrid, mode: str) -> str:
    """The map_server YAML text for ``grid`` stored in ``image``."""
    x, y, yaw = grid.origin
    return (
        f"image: {image}\n"
        f"mode: {mode}\n"
        f"resolution: {grid.resolution!r}\n"
        f"origin: [{x!r}, {y!r}, {yaw!r}]\n"
        "negate: 0\n"
        f"occupied_thresh: {OCCUPIED_THRESH}\n"
        f"free_thresh: {FREE_THRESH}\n"
    )


def save_map(
    grid: OccupancyGrid,
    yaml_path: str | Path,
    *,
    mode: str = "trinary",
    image_format: str = "pgm",
    durable: bool = False,
) -> Path:
    """Write ``grid`` as map_server YAML plus an image beside it (same stem).

    Args:
        mode: ``trinary`` (free/occupied/unknown) or ``scale`` (probabilities; forces PNG + alpha).
        image_format: ``pgm`` or ``png`` for trinary maps.
        durable: fsync each file before renaming it into place.

    Returns:
        Path of the YAML file.
    """
    if mode not in ("trinary", "scale"):
        raise ParameterError(f"mode must be 'trinary' or 'scale', got {mode!r}")
    if image_format not in ("pgm", "png"):
        raise ParameterError(f"image_format must be 'pgm' or 'png', got {image_format!r}")
    yp = Path(yaml_path)
    if yp.suffix.lower() not in (".yaml", ".yml"):
        raise ParameterError(f"map path must end in .yaml, got {yp.name!r}")
    if mode == "scale":
        image_path = yp.with_suffix(".png")
        atomic_write(image_path, encode_png(*scale_pixels(grid)), durable=durable)
    else:
        image_path = yp.with_suffix("." + image_format)
        pixels = trinary_pixels(grid)
        atomic_write(
            image_path,
            encode_pgm(pixels) if image_format == "pgm" else encode_png(pixels),
            durable=durable,
        )
    atomic_write(yp, map_yaml(image_path.name, grid, mode).encode(), durable=durable)
    return yp


def read_map(yaml_path: str | Path) -> OccupancyGrid:
    """Read a map_server map (YAML + image) with map_server's semantics for all three modes.

    ``occ = (255 - mean(colour)) / 255`` (after ``negate``); ``occ > occupied_thresh`` is 100,
    ``occ < free_thresh`` is 0; otherwise -1 in trinary mode (and where alpha < 255 in scale mode),
    else ``1 + 98 * (occ - free) / (occ_th - free)`` in scale mode. Raw mode keeps pixel values,
    with values above 100 read as unknown.
    """
    yp = Path(yaml_path)
    meta = _read_yaml(yp)
    grey, alpha = _read_image(yp.parent / meta["image"], str(yp))
    if meta["negate"]:
        grey = 255 - grey
    data = _interpret(grey.astype(np.float64), alpha, meta)
    return OccupancyGrid(
        data=np.ascontiguousarray(data[::-1]),
        resolution=meta["resolution"],
        origin=meta["origin"],
    )


def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        if path.stat().st_size > MAX_YAML_BYTES:
            raise MapFormatError(f"map YAML is larger than {MAX_YAML_BYTES} bytes", path=str(path))
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise MapFormatError(f"cannot read: {exc.strerror}", path=str(path)) from exc
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise MapFormatError(f"not valid YAML: {exc}", path=str(path)) from exc
    if not isinstance(doc, dict):
        raise MapFormatError("map YAML must be a mapping", path=str(path))
    try:
        meta = _validate_yaml(doc)
    except (KeyError, TypeError, ValueError) as exc:
        raise MapFormatError(f"invalid map YAML: {exc}", path=str(path)) from exc
    image = Path(meta["image"])
    if image.is_absolute() or ".." in image.parts:
        raise MapFormatError(
            f"image {meta['image']!r} must be a relative path beside the YAML", path=str(path)
        )
    return meta


def _validate_yaml(doc: dict[str, Any]) -> dict[str, Any]:
    for key in ("image", "resolution", "origin"):
        if key not in doc:
            raise KeyError(f"missing key {key!r}")
    res = float(doc["resolution"])
    if not (math.isfinite(res) and res > 0):
        raise ValueError(f"resolution must be finite and > 0, got {doc['resolution']!r}")
    origin = [float(v) for v in doc["origin"]]
    if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
        raise ValueError(f"origin must be [x, y, yaw], got {doc['origin']!r}")
    mode = str(doc.get("mode", "trinary"))
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    occ = float(doc.get("occupied_thresh", OCCUPIED_THRESH))
    free = float(doc.get("free_thresh", FREE_THRESH))
    if not 0.0 <= free < occ <= 1.0:
        raise ValueError(f"need 0 <= free_thresh < occupied_thresh <= 1, got {free}, {occ}")
    return {
        "image": str(doc["image"]),
        "resolution": res,
        "origin": (origin[0], origin[1], origin[2]),
        "mode": mode,
        "negate": bool(int(doc.get("negate", 0))),
        "occupied_thresh": occ,
        "free_thresh": free,
    }


def _read_image(path: Path, yaml_path: str) -> tuple[NDArray[np.uint8], NDArray[np.uint8] | None]:
    """Mean of the colour channels and the alpha channel (if any), rows top-down."""
    try:
        with Image.open(path) as image:
            w, h = image.size
            if w * h > MAX_PIXELS:
                raise MapFormatError(f"image of {w}x{h} pixels exceeds the limit", path=str(path))
            image.load()
            bands = image.getbands()
            arr = np.asarray(image)
    except MapFormatError:
        raise
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        raise MapFormatError(
            f"cannot read map image (named in {yaml_path}): {exc}", path=str(path)
        ) from exc
    if arr.dtype != np.uint8:
        arr = np.clip(arr, 0, 255).astype(np.uint8)
    if arr.ndim == 2:
        return arr, None
    has_alpha = bands[-1] == "A"
    colour = arr[..., :-1] if has_alpha else arr
    grey = np.round(colour.astype(np.float64).mean(axis=-1)).astype(np.uint8)
    return grey, (arr[..., -1] if has_alpha else None)


def _interpret(
    grey: NDArray[np.float64], alpha: NDArray[np.uint8] | None, meta: dict[str, Any]
) -> NDArray[np.int8]:
    if meta["mode"] == "raw":
        raw = grey.astype(np.int64)
        return np.where(raw > 100, -1, raw).astype(np.int8)
    occ = (255.0 - grey) / 255.0
    occ_th, free_th = meta["occupied_thresh"], meta["free_thresh"]
    out = np.full(grey.shape, -1, np.int8)
    if meta["mode"] == "scale":
        ratio = (occ - free_th) / (occ_th - free_th)
        scaled = (1 + 98 * ratio).astype(np.int8)
        between = (occ <= occ_th) & (occ >= free_th)
        if alpha is not None:
            between &= alpha == 255
        out[between] = scaled[between]
    out[occ > occ_th] = 100
    out[occ < free_th] = 0
    return out
