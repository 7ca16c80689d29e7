"""The scenario schema of the 2D LiDAR simulator, as frozen pydantic models.

A scenario is one YAML mapping (parsed from text by :func:`mapyard.sim.scenario.load_scenario`)::

    name: thesis_box              # required; seed, duration (s) and tick (s) are optional
    seed: 7
    duration: 24.0                # default run length of ``mapyard sim``
    tick: 0.01                    # physics step (default: the largest of 10, 5, 4, 2.5, 2, 1 ms
                                  # that divides every sensor period)
    map:                          # the base map: walls (and shelving) known before the survey
      kind: room                  # room (walled, inner area [0, w] x [0, h]) | empty | file
      size: [8.0, 6.0]            # inner size, m (room and empty)
      resolution: 0.05            # m per cell
      wall_thickness: 0.1         # m, a multiple of the resolution
      openings: [{lo: [19.9, 6.0], hi: [20.2, 7.2]}]   # rectangles cut out of the walls (doorways)
      # kind: file, file: willow.yaml   (a map_server map, path relative to the scenario file)
    objects:                      # static objects, cast analytically; id unique over objects+agents
      - {id: box, kind: box, center: [4.0, 3.0], size: [0.314, 0.222], yaw: 0.0}
      - {id: cyl, kind: cylinder, center: [5.0, 3.0], radius: 0.128}
      - {id: p1, kind: pallet, center: [3.0, 2.0], yaw: 1.5708}        # 1.2 x 0.8 m
      - {id: rack, kind: polygon, points: [[0, 0], [4, 0], [4, 1], [0, 1]],
         static_in_base_map: true}                                    # shelving: in the base map
      - {id: door, kind: box, center: [20.0, 6.6], size: [0.05, 1.2], present_until: 30.0}
    agents:                       # moving objects along waypoint paths
      - {id: alice, kind: person, radius: 0.25, path: [[1, 1], [9, 1]], speed: 1.2,
         pauses: [2.0, 0.0], mode: pingpong, start_time: 0.0}
      - {id: forklift, kind: moving_box, size: [2.5, 1.2], path: [[1, 5], [18, 5]], speed: 1.5}
    robot:                        # differential drive (TurtleBot 2 / Kobuki defaults)
      start: [1.0, 2.0, 0.0]      # x, y, yaw in the map frame
      wheel_base: 0.23
      max_v: 0.7                  # also min_v, max_w, accel_v, accel_w, decel_factor
      odometry: {alphas: [0.05, 0.01, 0.05, 0.01], wheel_scale: [1.0, 1.0], rate_hz: 50.0,
                 latency: 0.0}
    lidar: {model: lms100, latency: 0.072, mount: {x: 0.0, y: 0.0, yaw: 0.0, height: 0.3}}
    drive:                        # optional: how the robot moves when nothing else is given
      kind: waypoints             # waypoints (pure pursuit) | commands (timed v, w)
      waypoints: [[7.0, 2.0]]
      speed: 0.3

Objects flagged ``static_in_base_map`` are painted into the base map (shelving); the others are new
to a survey. ``present_from`` / ``present_until`` (s) give the interval ``[from, until)`` in which
an object exists (a door that opens is one that disappears). ``height`` (m, default 1.0) is an
object's top above the floor: an object lower than the laser's mounting height is not seen.
Angles are radians, lengths metres, times seconds; the map frame is REP 103 (x right, y up).
"""

from __future__ import annotations

import itertools
import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from mapyard.errors import ParameterError
from mapyard.sim.shapes import polygon_area, polygon_is_simple

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Point = tuple[Finite, Finite]
Identifier = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$")]
PALLET_SIZE = (1.2, 0.8)  # EUR pallet, m
TICK_CANDIDATES = (0.01, 0.005, 0.004, 0.0025, 0.002, 0.001)  # s, tried largest first


class ScenarioError(ParameterError):
    """A scenario (YAML text, mapping or drive file) does not follow the schema."""


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


def _is_multiple(value: float, unit: float) -> bool:
    ratio = value / unit
    return abs(ratio - round(ratio)) < 1e-6 * max(1.0, ratio)


class Rect(_Model):
    """An axis-aligned rectangle ``lo`` .. ``hi`` in the map frame, metres."""

    lo: Point
    hi: Point

    @model_validator(mode="after")
    def _ordered(self) -> Rect:
        if not (self.lo[0] < self.hi[0] and self.lo[1] < self.hi[1]):
            raise ValueError(f"need lo < hi in x and y, got lo={self.lo}, hi={self.hi}")
        return self


class MapConfig(_Model):
    """The base map: a walled room, an empty floor, or a map_server file read by the caller."""

    kind: Literal["room", "empty", "file"] = "room"
    size: tuple[Positive, Positive] = (8.0, 6.0)
    resolution: float = Field(default=0.05, gt=0.0, le=1.0)
    wall_thickness: NonNegative = 0.1
    openings: tuple[Rect, ...] = ()
    file: str | None = None

    @model_validator(mode="after")
    def _consistent(self) -> MapConfig:
        if (self.kind == "file") != (self.file is not None):
            raise ValueError("map.file is required for kind 'file' and only allowed there")
        if self.kind != "file":
            for value in self.size:
                if not _is_multiple(value, self.resolution):
                    raise ValueError(f"map.size {value} m is not a multiple of the resolution")
            if not _is_multiple(self.wall_thickness, self.resolution):
                raise ValueError(
                    f"map.wall_thickness {self.wall_thickness} m must be a multiple of the "
                    f"resolution {self.resolution} m (walls lie on cell boundaries)"
                )
        return self


class _Timed(_Model):
    id: Identifier
    present_from: NonNegative = 0.0
    present_until: Positive | None = None
    height: Positive = 1.0

    @model_validator(mode="after")
    def _interval(self) -> _Timed:
        if self.present_until is not None and self.present_until <= self.present_from:
            raise ValueError(
                f"{self.id}: present_until {self.present_until} must exceed present_from "
                f"{self.present_from}"
            )
        return self


class _StaticObject(_Timed):
    static_in_base_map: bool = False


class BoxObject(_StaticObject):
    """An oriented rectangle: ``size`` (length along its yaw, width), centre and yaw."""

    kind: Literal["box"]
    center: Point
    size: tuple[Positive, Positive]
    yaw: Finite = 0.0


class PalletObject(_StaticObject):
    """A pallet: a box of 1.2 x 0.8 m unless ``size`` says otherwise."""

    kind: Literal["pallet"]
    center: Point
    size: tuple[Positive, Positive] = PALLET_SIZE
    yaw: Finite = 0.0


class CylinderObject(_StaticObject):
    """A circle in the scan plane (a cylinder, a post, a round shelf)."""

    kind: Literal["cylinder"]
    center: Point
    radius: Positive


class PolygonObject(_StaticObject):
    """A simple polygon (shelving, irregular goods); vertices in either orientation."""

    kind: Literal["polygon"]
    points: tuple[Point, ...] = Field(min_length=3, max_length=256)

    @model_validator(mode="after")
    def _simple(self) -> PolygonObject:
        if abs(polygon_area(self.points)) < 1e-9:
            raise ValueError(f"{self.id}: polygon has zero area")
        if not polygon_is_simple(self.points):
            raise ValueError(f"{self.id}: polygon edges cross each other")
        return self


StaticObject = Annotated[
    BoxObject | PalletObject | CylinderObject | PolygonObject, Field(discriminator="kind")
]


class _Agent(_Timed):
    """Walks ``path`` at ``speed`` (m/s, one value or one per segment), waiting ``pauses`` (s)."""

    path: tuple[Point, ...] = Field(min_length=1, max_length=1024)
    speed: Positive | tuple[Positive, ...] = 1.0
    pauses: NonNegative | tuple[NonNegative, ...] = 0.0
    mode: Literal["once", "loop", "pingpong"] = "loop"
    start_time: NonNegative = 0.0

    def segment_count(self) -> int:
        n = len(self.path)
        return n if self.mode == "loop" and n > 1 else n - 1

    @model_validator(mode="after")
    def _lengths(self) -> _Agent:
        if isinstance(self.speed, tuple) and len(self.speed) != self.segment_count():
            raise ValueError(
                f"{self.id}: {len(self.speed)} speeds for {self.segment_count()} path segments "
                f"(mode {self.mode!r})"
            )
        if isinstance(self.pauses, tuple) and len(self.pauses) != len(self.path):
            raise ValueError(f"{self.id}: pauses needs one value per waypoint ({len(self.path)})")
        for a, b in itertools.pairwise(self.path):
            if math.dist(a, b) < 1e-6:
                raise ValueError(f"{self.id}: consecutive waypoints {a} and {b} coincide")
        return self


class PersonAgent(_Agent):
    """A walking person, a circle of ``radius`` at laser height."""

    kind: Literal["person"]
    radius: Positive = 0.25
    height: Positive = 1.75


class MovingBoxAgent(_Agent):
    """A moving oriented box (a forklift) whose long side follows the path direction."""

    kind: Literal["moving_box"]
    size: tuple[Positive, Positive] = (2.5, 1.2)
    height: Positive = 2.0


Agent = Annotated[PersonAgent | MovingBoxAgent, Field(discriminator="kind")]


class OdometryConfig(_Model):
    """Wheel odometry: Probabilistic Robotics' alpha1..alpha4 noise per period, wheel slip."""

    alphas: tuple[NonNegative, NonNegative, NonNegative, NonNegative] = (0.05, 0.01, 0.05, 0.01)
    wheel_scale: tuple[
        Annotated[float, Field(gt=0.5, lt=1.5)], Annotated[float, Field(gt=0.5, lt=1.5)]
    ] = (1.0, 1.0)
    rate_hz: float = Field(default=50.0, gt=0.0, le=1000.0)
    latency: NonNegative = 0.0


class RobotConfig(_Model):
    """Differential drive with a velocity smoother (defaults: a TurtleBot 2 / Kobuki base)."""

    start: tuple[Finite, Finite, Finite] = (0.0, 0.0, 0.0)
    wheel_base: Positive = 0.23
    max_v: Positive = 0.7
    min_v: float = Field(default=-0.3, le=0.0, allow_inf_nan=False)
    max_w: Positive = math.pi
    accel_v: Positive = 0.3
    accel_w: Positive = 3.5
    decel_factor: float = Field(default=1.0, ge=1.0, le=10.0)
    odometry: OdometryConfig = OdometryConfig()


LIDAR_PRESETS: dict[str, dict[str, float]] = {
    # SICK LMS100: 270 deg at 0.25 deg (1081 beams), 50 Hz, 0.5-20 m, 12 mm systematic+statistical
    "lms100": {
        "angle_min": math.radians(-135.0),
        "angle_increment": math.radians(0.25),
        "num_beams": 1081,
        "rate_hz": 50.0,
        "range_min": 0.5,
        "range_max": 20.0,
        "noise_sigma": 0.012,
    },
    # Hokuyo URG-04LX: 240 deg at 360/1024 deg (682 beams), 10 Hz, 0.02-5.6 m, ~10 mm
    "urg04lx": {
        "angle_min": -340.5 * 2 * math.pi / 1024,
        "angle_increment": 2 * math.pi / 1024,
        "num_beams": 682,
        "rate_hz": 10.0,
        "range_min": 0.02,
        "range_max": 5.6,
        "noise_sigma": 0.01,
    },
    # Hokuyo UTM-30LX: 270 deg at 0.25 deg (1081 beams), 40 Hz, 0.1-30 m, 30 mm
    "utm30lx": {
        "angle_min": math.radians(-135.0),
        "angle_increment": math.radians(0.25),
        "num_beams": 1081,
        "rate_hz": 40.0,
        "range_min": 0.1,
        "range_max": 30.0,
        "noise_sigma": 0.03,
    },
}


class MountConfig(_Model):
    """The laser's pose on ``base_link`` (x, y, yaw) and its height above the floor."""

    x: Finite = 0.0
    y: Finite = 0.0
    yaw: Finite = 0.0
    height: NonNegative = 0.3


class LidarConfig(_Model):
    """A 2D laser: a preset (``lms100``, ``urg04lx``, ``utm30lx``) or ``custom``; any field of
    the preset can be overridden. ``latency`` (s) is added to every scan's stamp."""

    model: Literal["lms100", "urg04lx", "utm30lx", "custom"] = "lms100"
    angle_min: Finite
    angle_increment: float = Field(gt=0.0, allow_inf_nan=False)
    num_beams: int = Field(ge=1, le=100_000)
    rate_hz: float = Field(gt=0.0, le=1000.0)
    range_min: NonNegative
    range_max: Positive
    noise_sigma: NonNegative
    latency: NonNegative = 0.0
    mount: MountConfig = MountConfig()

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        name = data.get("model", "lms100")
        return {**LIDAR_PRESETS.get(name, {}), **data}

    @model_validator(mode="after")
    def _ranges(self) -> LidarConfig:
        if self.range_min >= self.range_max:
            raise ValueError(f"range_min {self.range_min} must be below range_max")
        if self.angle_increment * (self.num_beams - 1) > 2 * math.pi + 1e-9:
            raise ValueError("the beams span more than 360 degrees")
        return self


class Command(_Model):
    """Velocity ``v`` (m/s) and turn rate ``w`` (rad/s), held from time ``at`` (s) on."""

    at: NonNegative
    v: Finite
    w: Finite = 0.0


class WaypointDrive(_Model):
    """Pure pursuit along the polyline start -> waypoints."""

    kind: Literal["waypoints"]
    waypoints: tuple[Point, ...] = Field(min_length=1, max_length=10_000)
    speed: Positive = 0.3
    lookahead: Positive = 0.5
    goal_tolerance: Positive = 0.1


class CommandDrive(_Model):
    """Timed velocity commands; each holds until the next, the last one forever."""

    kind: Literal["commands"]
    commands: tuple[Command, ...] = Field(min_length=1, max_length=1_000_000)

    @model_validator(mode="after")
    def _increasing(self) -> CommandDrive:
        times = [c.at for c in self.commands]
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ValueError("drive command times 'at' must be strictly increasing")
        return self


DriveConfig = Annotated[WaypointDrive | CommandDrive, Field(discriminator="kind")]


class DriveFile(_Model):
    """A drive file (``mapyard sim --drive PATH``): a mapping with one ``drive`` entry."""

    drive: DriveConfig


class ScenarioConfig(_Model):
    """A whole scenario: map, objects, agents, robot, laser, drive and seed."""

    name: Identifier
    description: str = Field(default="", max_length=4000)
    seed: int = Field(default=0, ge=0, lt=2**63)
    duration: float = Field(default=60.0, gt=0.0, le=86_400.0)
    tick: float | None = Field(default=None, gt=0.0, le=0.1)
    map: MapConfig = MapConfig()
    objects: tuple[StaticObject, ...] = Field(default=(), max_length=10_000)
    agents: tuple[Agent, ...] = Field(default=(), max_length=1_000)
    robot: RobotConfig = RobotConfig()
    lidar: LidarConfig = LidarConfig.model_validate({})
    drive: DriveConfig | None = None

    @model_validator(mode="after")
    def _cross_checks(self) -> ScenarioConfig:
        ids = [o.id for o in self.objects] + [a.id for a in self.agents]
        dupes = sorted({i for i in ids if ids.count(i) > 1})
        if dupes:
            raise ValueError(f"object/agent ids must be unique, repeated: {dupes}")
        self._check_tick()
        if self.map.kind != "file":
            x, y, _ = self.robot.start
            if not (0.0 <= x <= self.map.size[0] and 0.0 <= y <= self.map.size[1]):
                raise ValueError(f"robot.start {self.robot.start} lies outside the map area")
        return self

    def _periods(self) -> dict[str, float]:
        return {
            "lidar.rate_hz": 1.0 / self.lidar.rate_hz,
            "robot.odometry.rate_hz": 1.0 / self.robot.odometry.rate_hz,
        }

    def _check_tick(self) -> None:
        periods = self._periods()
        if self.tick is None:
            if not any(all(_is_multiple(p, t) for p in periods.values()) for t in TICK_CANDIDATES):
                raise ValueError(
                    f"no tick of {TICK_CANDIDATES} s divides the sensor periods {periods}: set tick"
                )
            return
        for name, period in periods.items():
            if not _is_multiple(period, self.tick):
                raise ValueError(
                    f"{name}: the period {period} s is not a multiple of tick {self.tick} s "
                    "(choose a tick that divides it)"
                )

    def physics_tick(self) -> float:
        """``tick``, or the largest of ``TICK_CANDIDATES`` dividing every sensor period, s."""
        if self.tick is not None:
            return self.tick
        periods = self._periods().values()
        return next(t for t in TICK_CANDIDATES if all(_is_multiple(p, t) for p in periods))
