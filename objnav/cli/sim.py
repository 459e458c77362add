"""`objnav record sim` and `objnav scene …`: simulated episodes and scene files."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli.args import (
    MAX_DURATION_S,
    add_json_argument,
    bounded_int,
    duration,
    field_of_view,
    finite_float,
    rate,
    seed,
    target_class,
)
from objnav.cli.serve import add_live_arguments, log_writer

if TYPE_CHECKING:
    from objnav.cli.args import Commands
    from objnav.episode import EpisodeConfig
    from recorders.sim.episode import EpisodeResult

# A pose's coordinates (m) and yaw (rad); the scene loader bounds every scene well inside this.
pose_value = finite_float(-1e4, 1e4)


def camera_sides() -> tuple[Callable[[str], int], Callable[[str], int]]:
    """Argument types for the simulated camera's width and height, with its limits."""
    from objnav.world.camera import MAX_HEIGHT, MAX_WIDTH, MIN_HEIGHT, MIN_WIDTH

    return (bounded_int(MIN_WIDTH, MAX_WIDTH, what="a number of pixels"),
            bounded_int(MIN_HEIGHT, MAX_HEIGHT, what="a number of pixels"))


def add_record_sim(sources: Commands) -> None:
    from objnav.strategy import Strategy

    width, height = camera_sides()

    sim = sources.add_parser(
        "sim", help="a closed-loop episode in the simulated apartment",
        description="Renders the scene (PyBullet TinyRenderer), runs the brain (oracle detector "
                    "and the chosen strategy) in a closed loop, and records every topic, the "
                    "scene, the configuration and the run metadata into LOG.")
    sim.add_argument("-o", "--output", type=Path, required=True, metavar="LOG",
                     help="the log to write")
    sim.add_argument("--scene", default="apartment",
                     help="a scene name from datasets/scenes or a path to a .toml")
    sim.add_argument("--target", type=target_class, default="cup", help="COCO class to find")
    sim.add_argument("--strategy", type=Strategy, choices=list(Strategy), default=Strategy.RANDOM,
                     help="the search strategy of the decision node")
    sim.add_argument("--model", default="default", metavar="MODEL",
                     help="semantic model for the semantic strategy: a name from datasets/models "
                          "(such as default, paper-office, paper-kitchen) or a file")
    sim.add_argument("--seed", type=seed, default=0,
                     help="seed of the start pose, odometry and depth noise")
    sim.add_argument("--max-time", type=duration, default=300.0, metavar="S",
                     help=f"episode limit in sim seconds, at most {MAX_DURATION_S:g}")
    sim.add_argument("--width", type=width, default=320, help="camera image width in pixels")
    sim.add_argument("--height", type=height, default=240, help="camera image height in pixels")
    sim.add_argument("--hfov", type=field_of_view, default=math.pi / 3, metavar="RAD",
                     help="horizontal field of view in radians (default: pi/3, the paper's "
                          "Kinect)")
    sim.add_argument("--camera-rate", type=rate, default=5.0, metavar="HZ",
                     help="RGB-D frames a second of sim time")
    sim.add_argument("--control-rate", type=rate, default=10.0, metavar="HZ",
                     help="control steps a second of sim time (odometry, /clock, /cmd_vel)")
    sim.add_argument("--depth-noise", action="store_true", help="Kinect-like depth noise")
    sim.add_argument("--detector-noise", action="store_true",
                     help="oracle misses 10 %%, jitters boxes by 2 px, takes laptops for TVs 10 %%")
    add_setting_arguments(sim)
    sim.add_argument("--png", type=Path, default=None, metavar="FILE",
                     help="also write the trajectory over the floor plan (default: LOG.png)")
    sim.add_argument("--force", action="store_true", help="overwrite LOG if it exists")
    add_live_arguments(sim, live_flag=True)
    add_json_argument(sim, "the episode's outcome")
    sim.set_defaults(run=run_record_sim)


def setting(value: str) -> tuple[str, str]:
    """--set KEY=VALUE: a field of the episode configuration (group.field inside camera, robot,
    oracle and frontier), its value typed like the field's and checked on the default configuration
    when the command line is parsed."""
    from objnav.episode import EpisodeConfig
    from replay.errors import ReplayError
    from replay.settings import apply_setting

    key, equals, text = value.partition("=")
    key, text = key.strip(), text.strip()
    if not equals or not key:
        raise argparse.ArgumentTypeError(f"{value!r} is not KEY=VALUE")
    try:
        if not math.isfinite(float(text)):
            raise argparse.ArgumentTypeError(f"{value!r}: not a finite number")
    except ValueError:
        pass  # not a number: typed by the field
    try:
        apply_setting(EpisodeConfig(), key, text)
    except ReplayError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("--set ")) from None
    return key, text


odometry_noise = finite_float(0.0, 1000.0, what="a scale")


def add_setting_arguments(parser: argparse.ArgumentParser,
                          reserved: dict[str, str] | None = None) -> None:
    """--set and --odometry-noise, as record sim and bench nav take them; ``reserved`` names
    the settings the command gives itself, with the flags that set them."""

    def checked(value: str) -> tuple[str, str]:
        key, text = setting(value)
        flag = (reserved or {}).get(key.partition(".")[0])
        if flag is not None:
            raise argparse.ArgumentTypeError(f"{key}: set by {flag}, not --set")
        return key, text

    checked.__name__ = "KEY=VALUE"
    parser.add_argument("--set", type=checked, action="append", default=[], dest="settings",
                        metavar="KEY=VALUE",
                        help="a setting of the episode configuration (repeatable): a field of "
                             "config.json, group.field inside camera, robot, oracle and frontier "
                             "(semantic-frontier's weights), e.g. "
                             "policy_on_map=false (the policy on the wheel odometry and a grid "
                             "grown from depth) or robot.odom_noise_per_m=0.01")
    parser.add_argument("--odometry-noise", type=odometry_noise, default=1.0, metavar="SCALE",
                        help="multiplies the sim's odometry errors: scale errors and noise per "
                             "metre and radian (robot.odom_error_scale in config.json)")


def settings_of(args: argparse.Namespace) -> tuple[tuple[str, str], ...]:
    """--odometry-noise (when not 1), then every --set in order, as (key, value) pairs."""
    scale = args.odometry_noise
    noise = (("robot.odom_error_scale", repr(scale)),) if scale != 1 else ()
    return (*noise, *args.settings)


def apply_settings(config: EpisodeConfig,
                   settings: tuple[tuple[str, str], ...]) -> EpisodeConfig:
    """``config`` with each (key, value) setting applied in turn."""
    from replay.settings import apply_setting

    for key, text in settings:
        config = apply_setting(config, key, text)
    return config


def config_from_flags(args: argparse.Namespace) -> EpisodeConfig:
    from objnav.episode import EpisodeConfig
    from objnav.perception.oracle import OracleConfig
    from objnav.world.camera import CameraConfig
    from recorders.sim.errors import SimError

    try:
        camera = CameraConfig(width=args.width, height=args.height, hfov_rad=args.hfov,
                              depth_noise=args.depth_noise)
    except ValueError as err:
        raise SimError(str(err)) from None
    oracle = (OracleConfig(miss_rate=0.1, box_jitter_px=2.0, confusion_rate=0.1)
              if args.detector_noise else OracleConfig())
    config = EpisodeConfig(scene=args.scene, target=args.target, strategy=args.strategy,
                           seed=args.seed, max_time_s=args.max_time, model=args.model,
                           control_rate_hz=args.control_rate, camera_rate_hz=args.camera_rate,
                           camera=camera, oracle=oracle)
    return apply_settings(config, settings_of(args))


def episode_inputs(config: EpisodeConfig) -> list[Path]:
    """The files an episode reads: its scene and, when it is a file, its semantic model."""
    from objnav.world.scene import resolve_scene

    inputs = [resolve_scene(config.scene)]
    if Path(config.model).is_file():
        inputs.append(Path(config.model))
    return inputs


def record_episode(config: EpisodeConfig, output: Path, force: bool, png: Path | None,
                   live_port: int | None = None) -> EpisodeResult:
    """Run and record one episode with a progress bar; returns its result."""
    import time
    from importlib import import_module

    from tqdm import tqdm

    from objnav.episode import model_bytes
    from objnav.outputs import atomic_path, check_outputs
    from objnav.world.scene import load_scene, resolve_scene
    from objnav.world.starts import target_footprints
    from recorders.sim.plot import plot_episode

    picture = png or output.with_suffix(".png")
    inputs = episode_inputs(config)
    # Both outputs, the scene, the target and the model are checked before LOG is created, and
    # so is the simulator itself (pybullet, the sim extra).
    check_outputs([output, picture], overwrite=force, inputs=inputs)
    import_module("recorders.sim.world")
    scene = load_scene(resolve_scene(config.scene))
    target_footprints(scene, config.target)
    model_bytes(config)
    started = time.perf_counter()
    bar = tqdm(total=config.max_time_s, unit="sim s", desc=f"{config.target} seed {config.seed}",
               leave=False, disable=None, bar_format="{desc}: {n:.1f}/{total:.0f} sim s {bar} {postfix}")
    last = [0.0]

    def progress(sim_s: float) -> None:
        sim_s = min(sim_s, config.max_time_s)
        if sim_s - last[0] >= 1.0 or sim_s >= config.max_time_s:
            bar.update(sim_s - last[0])
            last[0] = sim_s
            bar.set_postfix_str(f"{sim_s / max(time.perf_counter() - started, 1e-9):.1f}x real time")

    from recorders.sim.episode import run_episode

    try:
        # On an error the writer removes its temporary file: no stub log is left.
        with log_writer(output, force, live_port, inputs) as writer:
            result = run_episode(config, writer, progress)
    finally:
        bar.close()
    with atomic_path(picture, overwrite=force, inputs=[*inputs, output]) as temporary:
        plot_episode(scene, result.trajectory, config.target,
                     f"{config.target}, {config.strategy.value}, seed {config.seed}\n"
                     f"{result.summary_line()}", temporary)
    return result


def run_record_sim(args: argparse.Namespace) -> int:
    config = config_from_flags(args)
    result = record_episode(config, args.output, args.force, args.png,
                            args.port if args.live else None)
    if args.json:
        fmt.print_json(episode_json(args.output, args.png or args.output.with_suffix(".png"),
                                    config, result))
    else:
        print(f"{args.output}: {result.summary_line()}")
    return 0


def episode_json(log: Path, picture: Path, config: EpisodeConfig,
                 result: EpisodeResult) -> dict[str, object]:
    """How a recorded episode ended, as `record sim --json` prints it."""
    return {"log": log, "png": picture, "source": "sim", "scene": config.scene,
            "target": config.target, "strategy": config.strategy, "seed": config.seed,
            "outcome": result.outcome, "cause": result.cause, "time_s": result.time_s,
            "path_length_m": result.path_length_m, "shortest_path_m": result.shortest_path_m,
            "spl": result.spl, "target_seen": result.target_seen,
            "decisions": result.decisions, "frames": result.frames,
            "messages": result.messages}


def register_scene(commands: Commands) -> None:
    width, height = camera_sides()
    parser = commands.add_parser("scene", help="check and generate scene files")
    tools = parser.add_subparsers(dest="scene_command", metavar="TOOL", parser_class=type(parser))
    tools.required = True
    check = tools.add_parser("check", help="validate a scene file (name or path)")
    check.add_argument("scene", metavar="SCENE")
    check.set_defaults(run=run_scene_check)
    generate = tools.add_parser(
        "generate", help="a random apartment from placement rules",
        description="Writes a varied apartment (rooms, sizes, furniture, objects) from placement "
                    "rules; the same seed gives the same file byte for byte, and every generated "
                    "scene validates and has every room reachable.")
    generate.add_argument("--seed", type=seed, required=True, help="the generator's seed")
    generate.add_argument("-o", "--output", type=Path, required=True, metavar="FILE",
                          help="the scene file to write (.toml)")
    generate.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    generate.set_defaults(run=run_scene_generate)
    render = tools.add_parser(
        "render", help="what the robot's camera sees from a pose: RGB and depth PNGs",
        description="Renders the scene from the robot's camera at X Y YAW (m, m, rad) and "
                    "writes OUT (RGB) and, with --depth, a colour-mapped depth image.")
    render.add_argument("scene", metavar="SCENE")
    render.add_argument("--at", nargs=3, type=pose_value, required=True, metavar=("X", "Y", "YAW"),
                        help="the pose: metres, metres, radians")
    render.add_argument("-o", "--output", type=Path, required=True, metavar="OUT",
                        help="the RGB PNG to write")
    render.add_argument("--depth", type=Path, default=None, metavar="FILE",
                        help="also write the depth image, colour-mapped, as a PNG")
    render.add_argument("--width", type=width, default=320, help="image width in pixels")
    render.add_argument("--height", type=height, default=240, help="image height in pixels")
    render.add_argument("--force", action="store_true", help="overwrite existing files")
    render.set_defaults(run=run_scene_render)


def run_scene_check(args: argparse.Namespace) -> int:
    from objnav.world.reachability import free_space
    from objnav.world.scene import load_scene, resolve_scene

    path = resolve_scene(args.scene)
    scene = load_scene(path)
    space = free_space(scene, 0.18)
    classes = sorted({cls for _, cls in scene.detectables()})
    print(f"{path}: valid: {len(scene.rooms)} rooms, {len(scene.doors)} doors, "
          f"{len(scene.furniture)} furniture, {len(scene.objects)} objects, "
          f"{len(classes)} classes, {int(space.regions.max())} connected free region(s)")
    return 0


def run_scene_generate(args: argparse.Namespace) -> int:
    from objnav.outputs import check_output, write_bytes
    from objnav.world.scene import dump_scene
    from recorders.sim.generator import generate_scene

    check_output(args.output, overwrite=args.force)
    scene = generate_scene(args.seed)
    write_bytes(args.output, dump_scene(scene).encode(), overwrite=args.force)
    print(f"{args.output}: {len(scene.rooms)} rooms, {len(scene.furniture)} furniture, "
          f"{len(scene.objects)} objects")
    return 0


def run_scene_render(args: argparse.Namespace) -> int:
    import cv2
    import numpy as np

    from objnav.outputs import check_outputs, write_bytes
    from objnav.world.camera import CameraConfig
    from objnav.world.scene import load_scene, resolve_scene
    from recorders.sim.errors import SimError
    from recorders.sim.world import SimWorld

    source = resolve_scene(args.scene)
    # Every output before anything is rendered or written.
    check_outputs([args.output, args.depth], overwrite=args.force, inputs=[source])
    scene = load_scene(source)
    try:
        camera = CameraConfig(width=args.width, height=args.height)
    except ValueError as err:
        raise SimError(str(err)) from None
    x, y, yaw = args.at
    if scene.room_at(x, y) is None:
        raise SimError(f"{scene.source}: ({x}, {y}) is outside every room")
    with SimWorld(scene, camera, np.random.default_rng(0)) as world:
        frame = world.render(x, y, yaw)
    outputs = [(args.output, cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))]
    if args.depth is not None:
        depth = frame.depth_mm.astype(np.float64)
        scaled = (255 * np.clip(depth / 5000.0, 0, 1)).astype(np.uint8)
        coloured = cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO)
        coloured[depth == 0] = 0  # no reading: black
        outputs.append((args.depth, coloured))
    encoded: list[tuple[Path, bytes]] = []
    for path, image in outputs:
        ok, png = cv2.imencode(".png", image)
        if not ok:
            raise SimError(f"{path}: cannot encode PNG")
        encoded.append((path, png.tobytes()))
    for path, data in encoded:
        write_bytes(path, data, overwrite=args.force, inputs=[source])
    print(" ".join(str(path) for path, _ in outputs))
    return 0
