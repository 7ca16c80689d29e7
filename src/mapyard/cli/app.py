"""The ``mapyard`` command. Each command is a few lines around one core function."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mapyard.cli import maps as maps_cmd

app = typer.Typer(
    name="mapyard",
    help="Robot-specific 2D maps from shared 3D OctoMaps, and warehouse floor surveys.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)

JointOpt = Annotated[
    list[str] | None,
    typer.Option("--joint", "-j", help="Joint state NAME=VALUE (radians or metres); repeatable."),
]
PackageOpt = Annotated[
    list[Path] | None,
    typer.Option("--package-path", "-p", help="Folder searched for package:// meshes; repeatable."),
]


@app.command()
def info(
    map_path: Annotated[Path, typer.Argument(metavar="MAP", help="OctoMap .bt/.ot (gzip too).")],
    json_output: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Resolution, node and leaf counts, depths, bounding box, floor and ceiling of a 3D map."""
    raise typer.Exit(maps_cmd.info_command(map_path, json_output))


@app.command()
def extract(
    map_path: Annotated[Path, typer.Argument(metavar="MAP", help="OctoMap .bt/.ot (gzip too).")],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="OUT.yaml, or a folder with --robot.")
    ],
    slice_z: Annotated[
        float | None, typer.Option("--slice", help="Slice at this height (m).")
    ] = None,
    band: Annotated[
        tuple[float, float] | None,
        typer.Option("--band", help="Project the band ZMIN ZMAX (m).", show_default=False),
    ] = None,
    robot: Annotated[Path | None, typer.Option("--robot", help="URDF, xacro or SRDL.")] = None,
    laser: Annotated[str | None, typer.Option("--laser", help="Base laser link.")] = None,
    joint: JointOpt = None,
    package_path: PackageOpt = None,
    threshold: Annotated[float | None, typer.Option(help="Occupancy probability.")] = None,
    max_depth: Annotated[int, typer.Option(help="Octree depth of the cells (<=16).")] = 16,
    floor: Annotated[float, typer.Option(help="Floor height of the environment (m).")] = 0.0,
    clearance: Annotated[float, typer.Option(help="Obstacles start this high (m).")] = 0.05,
    scale: Annotated[bool, typer.Option(help="Also write the scale map of the band.")] = False,
    png: Annotated[bool, typer.Option(help="Also write PNG images.")] = True,
) -> None:
    """Extract 2D maps: a slice, a band projection, or both maps made for a robot."""
    raise typer.Exit(
        maps_cmd.extract_command(
            map_path,
            output,
            slice_z=slice_z,
            band=band,
            robot=robot,
            laser=laser,
            joints=joint or [],
            package_paths=package_path or [],
            options={
                "threshold": threshold,
                "max_depth": max_depth,
                "floor": floor,
                "clearance": clearance,
            },
            scale=scale,
            png=png,
        )
    )


@app.command()
def build(
    source: Annotated[
        Path, typer.Argument(metavar="SOURCE", help="Scan graph (.graph), PCD or PLY.")
    ],
    output: Annotated[Path, typer.Option("--output", "-o", help="OUT.bt or OUT.ot (.gz too).")],
    resolution: Annotated[float, typer.Option(help="Voxel size (m).")] = 0.1,
    max_range: Annotated[float, typer.Option(help="Cut rays at this range (m); < 0: none.")] = -1.0,
    origin: Annotated[
        tuple[float, float, float] | None,
        typer.Option(help="Sensor origin X Y Z (m) of a point cloud.", show_default=False),
    ] = None,
) -> None:
    """Build an octree with OctoMap's sensor model from a scan graph or a point cloud."""
    from mapyard.cli.build import build_command

    raise typer.Exit(
        build_command(source, output, resolution=resolution, max_range=max_range, origin=origin)
    )


@app.command("robot")
def robot_info(
    robot: Annotated[Path, typer.Argument(metavar="ROBOT", help="URDF, xacro or SRDL.")],
    laser: Annotated[str | None, typer.Option("--laser", help="Base laser link.")] = None,
    joint: JointOpt = None,
    package_path: PackageOpt = None,
    json_output: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Laser pose and height, height band, footprint and unresolved meshes of a robot."""
    from mapyard.cli.robot import robot_command

    raise typer.Exit(
        robot_command(
            robot, laser, maps_cmd.parse_joints(joint or []), package_path or [], json_output
        )
    )


@app.command()
def srdl(
    urdf: Annotated[Path, typer.Argument(metavar="ROBOT.urdf", help="URDF or xacro.")],
    output: Annotated[Path | None, typer.Option("--output", "-o", help="Output .owl.")] = None,
) -> None:
    """Write the SRDL (OWL, RDF/XML) description of a URDF robot."""
    from mapyard.cli.robot import srdl_command

    raise typer.Exit(srdl_command(urdf, output))


log_app = typer.Typer(help="2D laser logs: ROS 1/2 bags, MCAP, CARMEN, rover logs.")
app.add_typer(log_app, name="log")


@log_app.command("info")
def log_info(
    path: Annotated[Path, typer.Argument(metavar="LOG", help="Bag, MCAP, CARMEN or rover log.")],
    json_output: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Topics, counts, duration, scan geometry, frames and reader notes of a laser log."""
    from mapyard.cli.log import log_info_command

    raise typer.Exit(log_info_command(path, json_output))


@app.command()
def sim(
    scenario: Annotated[Path, typer.Argument(metavar="SCENARIO.yaml", help="Scenario file.")],
    record: Annotated[Path, typer.Option("--record", help="RUN.mcap or RUN.bag to write.")],
    drive: Annotated[
        str | None, typer.Option(help="Drive file (waypoints or timed commands), or 'teleop'.")
    ] = None,
    duration: Annotated[float | None, typer.Option(help="Simulated seconds.")] = None,
    seed: Annotated[int | None, typer.Option(help="Random seed (default: the scenario's).")] = None,
    overwrite: Annotated[bool, typer.Option(help="Replace an existing recording.")] = False,
) -> None:
    """Simulate a scenario (robot, LiDAR, people) and record it for Foxglove and RViz."""
    from mapyard.cli.sim import sim_command

    raise typer.Exit(sim_command(scenario, drive, record, duration, seed, overwrite=overwrite))


@app.command("map-from-log")
def map_from_log(
    log: Annotated[Path, typer.Argument(metavar="LOG", help="Bag, MCAP, CARMEN or rover log.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="MAP.yaml to write.")],
    poses: Annotated[
        str, typer.Option(help="'odom', 'log' (the log's reference trajectory) or a pose TOPIC.")
    ] = "odom",
    resolution: Annotated[float, typer.Option(help="Cell size (m).")] = 0.05,
    clear_max_range: Annotated[
        float, typer.Option(help="Max-range beams clear up to this range (m); 0: never.")
    ] = 0.0,
    offset: Annotated[float, typer.Option(help="Seconds added to scan stamps (latency).")] = 0.0,
    scan_topic: Annotated[str | None, typer.Option(help="Scan topic (default: the first).")] = None,
    max_scans: Annotated[int | None, typer.Option(help="Stop after this many scans.")] = None,
) -> None:
    """Build a map_server map from a laser log with known poses (OctoMap's sensor model in 2D)."""
    from mapyard.cli.mapping import map_from_log_command
    from mapyard.grid.config import MappingConfig

    config = MappingConfig(resolution=resolution, clear_max_range=clear_max_range)
    raise typer.Exit(
        map_from_log_command(
            log,
            output,
            poses=poses,
            config=config,
            offset_s=offset,
            scan_topic=scan_topic,
            max_scans=max_scans,
        )
    )


@app.command()
def demo(
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("out"),
    resolution: Annotated[float, typer.Option(help="Voxel size of the sample room (m).")] = 0.05,
) -> None:
    """Make the sample warehouse room and robot, and extract the robot's two maps."""
    raise typer.Exit(maps_cmd.demo_command(out, resolution))


# --- map service: serve, client, admin -------------------------------------------------------
@app.command()
def serve(
    data_dir: Annotated[Path | None, typer.Option(help="Store folder (MAPYARD_DATA_DIR).")] = None,
    host: Annotated[str | None, typer.Option(help="Address (default 127.0.0.1).")] = None,
    port: Annotated[int | None, typer.Option(help="Port (default 8000; 0: a free one).")] = None,
    database_url: Annotated[str | None, typer.Option(help="SQLAlchemy URL (PostgreSQL).")] = None,
    config: Annotated[Path | None, typer.Option(help="YAML settings file.")] = None,
    executor: Annotated[str | None, typer.Option(help="process or thread.")] = None,
    anonymous_read: Annotated[
        bool | None, typer.Option("--anonymous-read/--no-anonymous-read", help="Reads need no key.")
    ] = None,
    seed_sample: Annotated[
        bool, typer.Option("--seed-sample", help="Seed an empty store with the sample.")
    ] = False,
    log_level: Annotated[str, typer.Option(help="uvicorn log level.")] = "warning",
) -> None:
    """Run the map service (FastAPI on uvicorn); prints its URL. Docs at /docs."""
    from mapyard.cli.serve import serve_command

    overrides = {
        "data_dir": data_dir,
        "host": host,
        "port": port,
        "database_url": database_url,
        "executor": executor,
        "anonymous_read": anonymous_read,
    }
    raise typer.Exit(serve_command(overrides, config, seed_sample, log_level))


client_app = typer.Typer(help="Talk to a running map service.", no_args_is_help=True)
app.add_typer(client_app, name="client")
UrlOpt = Annotated[str, typer.Option("--url", envvar="MAPYARD_URL", help="Service URL.")]
KeyOpt = Annotated[str | None, typer.Option("--key", envvar="MAPYARD_API_KEY", help="API key.")]
DEFAULT_URL = "http://127.0.0.1:8000"


@client_app.command("create-env")
def client_create_env(
    name: Annotated[str, typer.Argument(help="Environment name.")],
    uid: Annotated[str | None, typer.Option(help="UID (default: from the name).")] = None,
    floor: Annotated[float, typer.Option(help="Floor height (m).")] = 0.0,
    description: Annotated[str, typer.Option(help="Description.")] = "",
    semantic: Annotated[Path | None, typer.Option(help="Semantic description (OWL).")] = None,
    url: UrlOpt = DEFAULT_URL,
    key: KeyOpt = None,
) -> None:
    """Create an environment."""
    from mapyard.cli import client as c

    fields = {"name": name, "floor": floor, "description": description, "semantic": semantic}
    raise typer.Exit(c.create_env_command(url, key, uid, **fields))


@client_app.command("upload-map")
def client_upload_map(
    env: Annotated[str, typer.Argument(help="Environment UID.")],
    path: Annotated[Path, typer.Argument(help="OctoMap .bt/.ot (gzip too).")],
    url: UrlOpt = DEFAULT_URL,
    key: KeyOpt = None,
) -> None:
    """Upload a 3D map as the environment's next version."""
    from mapyard.cli import client as c

    raise typer.Exit(c.upload_map_command(url, key, env, path))


@client_app.command("add-robot")
def client_add_robot(
    path: Annotated[Path, typer.Argument(help="URDF, xacro or SRDL.")],
    meshes: Annotated[Path | None, typer.Option(help="zip/tar of the meshes.")] = None,
    robot_id: Annotated[str | None, typer.Option("--id", help="Robot id.")] = None,
    url: UrlOpt = DEFAULT_URL,
    key: KeyOpt = None,
) -> None:
    """Add a robot."""
    from mapyard.cli import client as c

    raise typer.Exit(c.add_robot_command(url, key, path, meshes, robot_id))


@client_app.command("request")
def client_request(
    env: Annotated[str | None, typer.Option("--env", help="Environment UID.")] = None,
    sparql_query: Annotated[
        str | None, typer.Option("--sparql", help="Query selecting envs.")
    ] = None,
    robot: Annotated[str | None, typer.Option(help="Stored robot id.")] = None,
    robot_file: Annotated[Path | None, typer.Option(help="Inline URDF or SRDL file.")] = None,
    laser: Annotated[str | None, typer.Option(help="Laser link name or IRI.")] = None,
    joint: JointOpt = None,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Download maps here.")] = None,
    url: UrlOpt = DEFAULT_URL,
    key: KeyOpt = None,
) -> None:
    """Request the robot's maps of environments (by UID or SPARQL)."""
    from mapyard.cli import client as c

    body: dict[str, object] = {"environment": env, "sparql": sparql_query, "robot": robot}
    if robot_file is not None:
        text = robot_file.read_text(encoding="utf-8")
        body["srdl" if "<rdf:RDF" in text[:4000] else "urdf"] = text
    body |= {"laser": laser, "joints": maps_cmd.parse_joints(joint or []) or None}
    raise typer.Exit(c.request_command(url, key, body, out))


@client_app.command("sparql")
def client_sparql(
    query: Annotated[str, typer.Argument(help="SPARQL query (SELECT/ASK/CONSTRUCT/DESCRIBE).")],
    url: UrlOpt = DEFAULT_URL,
    key: KeyOpt = None,
) -> None:
    """Run a read-only SPARQL query."""
    from mapyard.cli import client as c

    raise typer.Exit(c.sparql_command(url, key, query))


@client_app.command("events")
def client_events(
    after: Annotated[int | None, typer.Option(help="Replay events after this seq.")] = None,
    count: Annotated[int | None, typer.Option(help="Stop after this many.")] = None,
    url: UrlOpt = DEFAULT_URL,
    key: KeyOpt = None,
) -> None:
    """Follow the service's events (JSON lines)."""
    from mapyard.cli import client as c

    raise typer.Exit(c.events_command(url, key, after, count))


admin_app = typer.Typer(help="Administer a map service store.", no_args_is_help=True)
app.add_typer(admin_app, name="admin")
DataDirOpt = Annotated[Path | None, typer.Option(help="Store folder (MAPYARD_DATA_DIR).")]
DbUrlOpt = Annotated[str | None, typer.Option(help="SQLAlchemy URL (MAPYARD_DATABASE_URL).")]


@admin_app.command("create-key")
def admin_create_key(
    scope: Annotated[str, typer.Option(help="read, write or admin.")] = "admin",
    name: Annotated[str, typer.Option(help="A note on who holds it.")] = "",
    data_dir: DataDirOpt = None,
    database_url: DbUrlOpt = None,
) -> None:
    """Create an API key and print it (shown once; stored hashed)."""
    from mapyard.cli.admin import create_key_command

    raise typer.Exit(create_key_command(data_dir, database_url, scope, name))


@admin_app.command("revoke-key")
def admin_revoke_key(
    key_id: Annotated[str, typer.Argument(help="The id part of the key (myd_<id>_...).")],
    data_dir: DataDirOpt = None,
    database_url: DbUrlOpt = None,
) -> None:
    """Revoke an API key."""
    from mapyard.cli.admin import revoke_key_command

    raise typer.Exit(revoke_key_command(data_dir, database_url, key_id))


# --- occupied-area survey --------------------------------------------------------------------
Triple = tuple[float, float, float]


@app.command("survey")
def survey(
    output: Annotated[Path, typer.Option("--output", "-o", help="Output folder.")],
    map_path: Annotated[
        Path | None, typer.Option("--map", help="Base map (map_server YAML).")
    ] = None,
    log: Annotated[Path | None, typer.Option("--log", help="Bag, MCAP, CARMEN or rover log.")] = (
        None
    ),
    scenario: Annotated[
        Path | None, typer.Option("--scenario", help="Simulate this scenario and survey the run.")
    ] = None,
    poses: Annotated[
        str | None,
        typer.Option(help="Log: reference (default), odometry. Scenario: ground-truth, odometry."),
    ] = None,
    scan_topic: Annotated[str | None, typer.Option(help="Log's LaserScan topic.")] = None,
    odom_topic: Annotated[str | None, typer.Option(help="Log's odometry topic or 'tf'.")] = None,
    pose_topic: Annotated[
        str | None, typer.Option(help="Log's reference pose topic (e.g. /pose_ground_truth).")
    ] = None,
    start: Annotated[
        Triple | None, typer.Option(help="Map pose X Y YAW of the first odometry sample.")
    ] = None,
    frame_to_map: Annotated[
        Triple, typer.Option(help="Pose X Y YAW of the reference's frame in the map.")
    ] = (0.0, 0.0, 0.0),
    time_offset: Annotated[float, typer.Option(help="Seconds added to scan stamps.")] = 0.0,
    config: Annotated[Path | None, typer.Option(help="Survey settings (YAML).")] = None,
    zones: Annotated[Path | None, typer.Option(help="Zones YAML: {zones: [{name, polygon}]}.")] = (
        None
    ),
    seed: Annotated[int | None, typer.Option(help="Scenario: seed of the run.")] = None,
    duration: Annotated[float | None, typer.Option(help="Scenario: seconds to simulate.")] = None,
) -> None:
    """Find and measure what became occupied since the base map was made (m², outlines)."""
    from mapyard.cli.survey import survey_command

    topics = {"scan_topic": scan_topic, "odom_topic": odom_topic, "pose_topic": pose_topic}
    raise typer.Exit(
        survey_command(
            out_dir=output,
            map_path=map_path,
            log_path=log,
            scenario_path=scenario,
            poses=poses,
            topics=topics,
            start=start,
            frame_to_map=frame_to_map,
            time_offset=time_offset,
            config_path=config,
            zones_path=zones,
            seed=seed,
            duration=duration,
        )
    )


@app.command("eval-survey")
def eval_survey(
    scenarios: Annotated[list[Path], typer.Argument(metavar="SCENARIO...", help="Scenarios.")],
    seeds: Annotated[str, typer.Option(help="Seeds, e.g. 1-20 or 1,4,9.")] = "1-20",
    path_offset: Annotated[
        list[str] | None, typer.Option(help="Move the robot's path by DX,DY metres; repeatable.")
    ] = None,
    poses: Annotated[str, typer.Option(help="ground-truth or odometry.")] = "ground-truth",
    config: Annotated[Path | None, typer.Option(help="Survey settings (YAML).")] = None,
    out: Annotated[Path | None, typer.Option("--out", help="Write the results as JSON.")] = None,
) -> None:
    """Accuracy of the survey against scenarios' ground truth over seeds and robot paths."""
    from mapyard.cli.survey import eval_survey_command

    raise typer.Exit(
        eval_survey_command(
            scenarios,
            seeds=seeds,
            offsets=path_offset or [],
            config_path=config,
            out_path=out,
            poses=poses,
        )
    )
