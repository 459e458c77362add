"""`objnav detect LOG -o OUT`: re-run detection over a log's colour images with a learned detector."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli.args import MAX_IMAGE_SIDE, add_json_argument, finite_float, positive_float

if TYPE_CHECKING:
    from objnav.cli.args import Commands


def input_size(value: str) -> tuple[int, int]:
    """``640`` (square) or ``640x480`` (width x height)."""
    width, sep, height = value.lower().partition("x")
    try:
        size = (int(width), int(height if sep else width))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r} is not N or WxH (e.g. 640 or 640x480)") from None
    if not all(1 <= side <= MAX_IMAGE_SIDE for side in size):
        raise argparse.ArgumentTypeError(f"{value} is out of range (each side in "
                                         f"1..{MAX_IMAGE_SIDE})")
    return size


unit_interval = finite_float(0.0, 1.0)


def register(commands: Commands) -> None:
    from objnav.detector_kinds import LEARNED_DETECTORS, DetectorKind, Fit, YoloLayout

    parser = commands.add_parser(
        "detect", help="re-run detection over a log's colour images with a learned detector",
        description="Runs a learned detector on every colour image of LOG (with the nearest depth "
                    "image and the camera info, where the log has them, for each detection's "
                    "pixel count and position) and writes OUT: every message of LOG copied byte "
                    "for byte, with /detections replaced by the new detector's, stamped like the "
                    "images, and the detector's provenance in the run metadata. Weights are read "
                    "from local files only; nothing is downloaded.")
    parser.add_argument("log", type=Path, metavar="LOG")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="OUT",
                        help="the log to write: LOG with the new detections")
    parser.add_argument("--detector", type=DetectorKind, choices=list(LEARNED_DETECTORS),
                        default=DetectorKind.TORCHSCRIPT,
                        help="torchscript: a YOLO-style TorchScript export (YOLOv5 or YOLOv8 "
                             "outputs); maskrcnn: torchvision's Mask R-CNN, a TorchScript export "
                             "or (with torchvision) a state dict")
    parser.add_argument("--weights", type=Path, required=True, metavar="FILE",
                        help="the detector's weights")
    parser.add_argument("--threshold", type=unit_interval, default=None, metavar="X",
                        help="minimum score (default: 0.25 torchscript, 0.5 maskrcnn)")
    parser.add_argument("--iou", type=unit_interval, default=0.45, metavar="X",
                        help="torchscript: IoU above which a box of the same class is suppressed")
    parser.add_argument("--input-size", type=input_size, default=None, metavar="N|WxH",
                        help="torchscript: network input (default: the file's config.txt, else 640)")
    parser.add_argument("--layout", type=YoloLayout, choices=list(YoloLayout),
                        default=YoloLayout.AUTO, help="torchscript: output layout (auto: by shape)")
    parser.add_argument("--fit", type=Fit, choices=list(Fit), default=Fit.LETTERBOX,
                        help="torchscript: letterbox (keep the aspect, pad) or stretch the image")
    parser.add_argument("--max-depth-offset", type=positive_float, default=None, metavar="S",
                        help="pair a colour image with the nearest depth image within S seconds "
                             "(default 0.02)")
    parser.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    add_json_argument(parser, "the summary")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from objnav.outputs import check_output
    from objnav.perception import LearnedOptions, build_detector
    from replay.detect import DEFAULT_MAX_DEPTH_OFFSET_S, detect_log, require_images
    from replay.reader import LogReader

    check_output(args.output, overwrite=args.force, inputs=[args.log, args.weights])
    offset = DEFAULT_MAX_DEPTH_OFFSET_S if args.max_depth_offset is None else args.max_depth_offset
    with LogReader(args.log) as reader:
        frames = require_images(reader)
        detector = build_detector(args.detector, LearnedOptions(
            args.weights, args.threshold, args.iou, args.input_size, args.layout, args.fit))
        with tqdm(total=frames, unit="frame", leave=False, disable=None) as bar:
            summary = detect_log(reader, args.output, detector, detector.provenance(),
                                 overwrite=args.force, max_depth_offset_s=offset,
                                 progress=bar.update)
    if args.json:
        fmt.print_json({
            "log": str(summary.source), "output": str(summary.output),
            "detector": args.detector.value, "frames": summary.frames,
            "frames_with_depth": summary.frames_with_depth, "detections": summary.detections,
            "classes": dict(summary.classes.most_common()), "copied": summary.copied,
            "replaced": summary.replaced, "ms_per_frame": round(summary.ms_per_frame, 3)})
        return 0
    classes = ", ".join(f"{name} {n}" for name, n in summary.classes.most_common(8))
    more = len(summary.classes) - 8
    print(f"{summary.source}: {args.detector.value} on {summary.frames} frames "
          f"({summary.frames_with_depth} with depth), {summary.ms_per_frame:.1f} ms per frame: "
          f"{summary.detections} detections" + (f" ({classes}{', …' if more > 0 else ''})"
                                                if classes else ""))
    print(f"{summary.output}: written; {summary.replaced} /detections messages replaced, "
          f"{summary.copied} messages copied")
    return 0
