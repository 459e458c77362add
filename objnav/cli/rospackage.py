"""`objnav export ros-package DIR`: the colcon package objnav_msgs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli.args import add_json_argument

if TYPE_CHECKING:
    from objnav.cli.args import Commands


def register_export(formats: Commands) -> None:
    """Adds ``ros-package`` to the formats of ``objnav export``."""
    parser = formats.add_parser(
        "ros-package", help="the ROS 2 package objnav_msgs (colcon), for ros2 bag play and echo",
        description="Writes the colcon package objnav_msgs into DIR: package.xml, CMakeLists.txt "
                    "(rosidl_generate_interfaces) and the .msg files objnav's logs are written "
                    "from, with the packages they use (vision_msgs, std_msgs, ...) as "
                    "dependencies. Put DIR in a workspace's src/ and build it with colcon.")
    parser.add_argument("directory", type=Path, metavar="DIR",
                        help="where to write the package")
    parser.add_argument("--force", action="store_true",
                        help="replace DIR if it is an objnav_msgs package (without it a "
                             "non-empty DIR is refused)")
    add_json_argument(parser, "the package written")
    parser.set_defaults(run=run_export_ros_package)


def run_export_ros_package(args: argparse.Namespace) -> int:
    from recorders.bags.rospackage import PACKAGE, export_ros_package

    package = export_ros_package(args.directory, overwrite=args.force)
    if args.json:
        fmt.print_json({"directory": package.directory, "format": "ros-package",
                        "package": PACKAGE, "messages": list(package.messages),
                        "dependencies": list(package.dependencies)})
        return 0
    print(f"wrote {package.directory}: ROS 2 package {PACKAGE}, {len(package.messages)} messages "
          f"({', '.join(package.messages)}), depends on {', '.join(package.dependencies)}")
    print(f"build it in a colcon workspace: colcon build --packages-select {PACKAGE}")
    return 0
