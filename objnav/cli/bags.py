"""`objnav import BAG…|DIR` and `objnav export rosbag2 LOG DIR`: ROS bags (and dataset folders)
in, ROS 2 bags out."""

from __future__ import annotations

import argparse
import errno
import sys
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli import rospackage
from objnav.cli.args import add_json_argument

if TYPE_CHECKING:
    from objnav.cli.args import Commands
    from recorders.bags.summary import ImportSummary
    from recorders.folders.camera import Preset
    from recorders.folders.source import SourceFormat

PROFILE_HELP = ("a shipped topic mapping in datasets/profiles (see --list-profiles); without "
                "--profile or --map every topic of a supported type is kept under its own name, "
                "contract topics converted to the contract")


def _shipped_names() -> str:
    try:
        from recorders.bags.profiles import shipped_profile_names

        return ", ".join(shipped_profile_names()) or "none"
    except Exception:  # --help must work even where the datasets folder is missing
        return "none found"


def _formats() -> list[SourceFormat]:
    from recorders.folders.source import SourceFormat

    return list(SourceFormat)


def _presets() -> list[Preset]:
    from recorders.folders.camera import Preset

    return list(Preset)


def register(commands: Commands) -> None:
    parser = commands.add_parser(
        "import", help="import ROS 1 / ROS 2 bags, a TUM RGB-D folder or an image folder",
        description="Reads ROS 1 .bag files, ROS 2 bag directories (sqlite3 or mcap) and bare "
                    "ROS 2 .mcap files, merges them in receive-time order and writes one objnav "
                    "log: mapped topics converted onto the log contract (rgb8 colour, 16UC1 mm "
                    "depth, poses, detections), others kept as they are or skipped, and a table "
                    "of what became of every topic. A mapped topic of which nothing converts, or "
                    "depth of nothing but zeros, is an error unless --allow-partial. Or reads one "
                    "folder: a TUM RGB-D dataset folder (rgb.txt, depth.txt, groundtruth.txt, "
                    "accelerometer.txt) or a folder of colour and depth images (rgb/ and depth/, "
                    "or NAME.png beside NAME_depth.png; timestamps.txt or --rate), told apart by "
                    "their content.",
        epilog=f"shipped profiles: {_shipped_names()}")
    parser.add_argument("bags", nargs="*", type=Path, metavar="BAG|DIR",
                        help="ROS 1 .bag files, ROS 2 bag directories or .mcap files (merged), "
                             "or one TUM RGB-D or image folder")
    parser.add_argument("-o", "--output", type=Path, metavar="LOG", help="the log to write")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--profile", metavar="NAME", help=PROFILE_HELP)
    which.add_argument("--map", type=Path, metavar="FILE",
                       help="your own topic mapping (the profile TOML schema)")
    parser.add_argument("--keep-unmapped", action="store_true",
                        help="keep the topics the profile does not name, as they are")
    parser.add_argument("--target", default="", metavar="CLASS",
                        help="the object the robot was looking for (run metadata)")
    parser.add_argument("--list-profiles", action="store_true",
                        help="list the shipped profiles and what each maps, then exit")
    parser.add_argument("--force", action="store_true", help="overwrite LOG if it exists")
    parser.add_argument("--allow-partial", action="store_true",
                        help="write the log even when a mapped topic converted nothing or its "
                             "depth only zeros (the table says which)")
    parser.add_argument("--depth-scale", metavar="N",
                        help="depth values a metre, for every depth image (TUM PNGs 5000, "
                             "16-bit millimetres 1000, 32FC1 metres 1): default from the format; "
                             "--depth-scale 1000 reads 32FC1 depth that holds millimetres")
    folders = parser.add_argument_group("folders (TUM RGB-D and image folders)")
    folders.add_argument("--format", choices=[f.value for f in _formats()],
                         help="what DIR is, where its content says two things")
    camera = folders.add_mutually_exclusive_group()
    camera.add_argument("--camera", choices=[p.value for p in _presets()],
                        help="the TUM benchmark's calibration of that Kinect (default for a TUM "
                             "folder: the one its name says, freiburg1/2/3)")
    camera.add_argument("--calibration", type=Path, metavar="FILE",
                        help="a ROS camera_info YAML (as camera_calibration writes it) or an "
                             "OpenCV calibration YAML")
    folders.add_argument("--rate", metavar="HZ",
                         help="image folders without timestamps.txt: frames at this rate from 0 s")
    add_json_argument(parser, "what became of every topic (or, with --list-profiles, the "
                              "profiles)")
    parser.set_defaults(run=run_import)

    export = commands.add_parser("export", help="write a log in another format")
    formats = export.add_subparsers(dest="export_format", metavar="FORMAT",
                                    parser_class=type(export))
    formats.required = True
    rosbag2 = formats.add_parser(
        "rosbag2", help="a ROS 2 bag directory (metadata.yaml + mcap or sqlite3)",
        description="Writes the log as a ROS 2 bag directory with rosbags' rosbag2 writer: every "
                    "topic with its type, definition, type hash and offered QoS, the metadata "
                    "records as custom_data. Attachments have no place in a ROS 2 bag and are "
                    "listed as left out.")
    rosbag2.add_argument("log", type=Path, metavar="LOG", help="the log to export")
    rosbag2.add_argument("directory", type=Path, metavar="DIR", help="the bag directory to write")
    rosbag2.add_argument("--storage", choices=["mcap", "sqlite3"], default="mcap",
                         help="the bag's storage plugin")
    rosbag2.add_argument("--force", action="store_true", help="replace DIR if it is a bag")
    add_json_argument(rosbag2, "the exported topics")
    rosbag2.set_defaults(run=run_export)
    rospackage.register_export(formats)


def _check_not_a_loop(path: Path) -> None:
    from recorders.bags.errors import BagError

    try:
        path.stat()
    except OSError as err:
        if err.errno == errno.ELOOP:
            raise BagError(f"{path}: is a loop of symbolic links (it names no file)") from None


def run_import(args: argparse.Namespace) -> int:
    from recorders.bags import profiles
    from recorders.bags.errors import BagError
    from recorders.folders.detect import detect_format
    from recorders.folders.source import SourceFormat

    if args.list_profiles:
        if args.json:
            fmt.print_json({"profiles": list(profiles.shipped_profiles())})
            return 0
        for shipped in profiles.shipped_profiles():
            print("\n".join(profiles.describe_profile(shipped)))
        return 0
    if not args.bags:
        raise BagError("give at least one BAG or DIR (or --list-profiles)")
    if args.output is None:
        raise BagError("give the log to write with -o LOG")
    for path in args.bags:
        _check_not_a_loop(path)
    from objnav.outputs import check_output

    check_output(args.output, overwrite=args.force, inputs=args.bags)
    forced = SourceFormat(args.format) if args.format else None
    kinds = [detect_format(path, forced) for path in args.bags]
    folder = next((k for k in kinds if k is not SourceFormat.BAG), None)
    if folder is None:
        return _import_bags(args)
    if len(args.bags) > 1:
        raise BagError(f"{args.bags[kinds.index(folder)]}: a {folder.value} folder is imported on "
                       "its own, not with other inputs")
    return _import_folder(args, folder)


def _depth_scale(text: str | None) -> Fraction | None:
    from recorders.folders.stamps import positive_fraction

    if text is None:
        return None
    return positive_fraction(text, "--depth-scale", "depth units a metre")


def _import_bags(args: argparse.Namespace) -> int:
    from recorders.bags import profiles
    from recorders.bags.errors import BagError, IncompleteImportError, NothingToImportError
    from recorders.bags.importer import ImportOptions, import_bags

    folder_only = [flag for flag, value in (("--camera", args.camera), ("--calibration",
                   args.calibration), ("--rate", args.rate)) if value is not None]
    if folder_only:
        raise BagError(f"{folder_only[0]} is for TUM and image folders, not bags")
    profile: profiles.Profile | None = None
    if args.profile:
        profile = profiles.load_profile(args.profile)
    elif args.map:
        profile = profiles.load_profile_file(args.map)
    try:
        summary = import_bags(args.bags, args.output, ImportOptions(
            profile=profile, overwrite=args.force, keep_unmapped=args.keep_unmapped,
            target=args.target, progress=True, allow_partial=args.allow_partial,
            depth_per_metre=_depth_scale(args.depth_scale)))
    except (IncompleteImportError, NothingToImportError) as err:
        if err.summary is not None:  # what did convert, and what did not, is the point
            _print_summary(err.summary, args.json, written=False)
        raise
    if _print_summary(summary, args.json, written=True):
        topics = len({r.target for r in summary.rows if r.written})
        print(f"\nwrote {args.output}: {summary.written} messages on {topics} topics from "
              f"{len(args.bags)} bag{'' if len(args.bags) == 1 else 's'} "
              f"(profile {summary.profile})")
    return 0


def _print_summary(summary: ImportSummary, as_json: bool, *, written: bool) -> bool:
    """The import's table, or its JSON document (the summary the log keeps, with whether the
    log was written); True when the human text goes on."""
    if as_json:
        fmt.print_json({**summary.to_json(), "written": written,
                        "messages_written": summary.written,
                        "topics_written": len({r.target for r in summary.rows if r.written})})
        return False
    print("\n".join(summary.table()))
    return True



def _import_folder(args: argparse.Namespace, kind: SourceFormat) -> int:
    from recorders.bags.errors import BagError, IncompleteImportError
    from recorders.folders.camera import Preset
    from recorders.folders.imagefolder import read_image_folder
    from recorders.folders.importer import FolderImportOptions, import_folder
    from recorders.folders.source import SourceFormat
    from recorders.folders.stamps import parse_rate
    from recorders.folders.tum import read_tum_folder

    root = args.bags[0]
    bag_only = [flag for flag, value in (("--profile", args.profile), ("--map", args.map),
                ("--keep-unmapped", args.keep_unmapped or None)) if value is not None]
    if bag_only:
        raise BagError(f"{bag_only[0]} is for bags; {root} is a {kind.value} folder")
    if kind is SourceFormat.TUM:
        if args.rate is not None:
            raise BagError(f"--rate is for image folders; {root} is a TUM folder with its own "
                           "timestamps")
        run = read_tum_folder(root)
    else:
        run = read_image_folder(root, parse_rate(args.rate) if args.rate is not None else None)
    try:
        summary = import_folder(run, args.output, FolderImportOptions(
            camera=Preset(args.camera) if args.camera else None, calibration=args.calibration,
            depth_per_metre=_depth_scale(args.depth_scale), overwrite=args.force,
            target=args.target, progress=True, allow_partial=args.allow_partial))
    except IncompleteImportError as err:
        _print_summary(err.summary, args.json, written=False)
        raise
    if _print_summary(summary, args.json, written=True):
        topics = len({r.target for r in summary.rows if r.written})
        print(f"\nwrote {args.output}: {summary.written} messages on {topics} topics from the "
              f"{kind.value} folder {root}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    from recorders.bags.export import ExportTopic, Storage, export_rosbag2
    from replay.reader import LogReader

    with LogReader(args.log) as reader:
        index = reader.index
        topics = []
        for info in reader.topics():
            channel = index.channels[info.channel_ids[0]]
            schema = index.schemas.get(channel.schema_id)
            topics.append(ExportTopic(info.topic, info.msgtype, info.schema_encoding,
                                      schema.data.decode("utf-8") if schema else ""))
        custom = {f"{name}.{key}": value for name, record in reader.metadata().items()
                  for key, value in record.items()}
        left_out = tuple(f"attachment {a.name}" for a in index.attachments)
        result = export_rosbag2(
            topics, ((m.topic, m.log_time_ns, m.data) for m in reader.raw_messages()),
            args.directory, source=str(args.log), storage=Storage(args.storage),
            overwrite=args.force, custom_data=custom, left_out=left_out)
    if args.json:
        fmt.print_json({
            "directory": result.directory, "format": "rosbag2", "storage": result.storage,
            "serialization": "cdr", "messages": result.messages, "start_ns": result.start_ns,
            "end_ns": result.end_ns,
            "topics": [{"topic": t.topic, "type": t.msgtype, "count": t.count,
                        "durability": t.durability} for t in result.topics],
            "left_out": list(result.left_out)})
    else:
        print(f"wrote {result.directory}: ROS 2 bag ({result.storage.value} storage, cdr), "
              f"{result.messages} messages on {len(result.topics)} topics, "
              f"{fmt.duration(result.end_ns - result.start_ns)}")
        for topic in result.topics:
            print(f"  {topic.topic}  {topic.msgtype}  {topic.count} msgs  qos {topic.durability}")
    if result.left_out:
        print(f"left out (no place in a ROS 2 bag): {', '.join(result.left_out)}", file=sys.stderr)
    return 0
