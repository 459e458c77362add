"""One picture of a log at one moment, panel for panel as a Foxglove layout lays it out.

Where Foxglove cannot run (no display, no network to its web app), this shows what a log opened
with the layout looks like: the layout's split tree places the panels, their settings say which
topics each one shows and how, their titles title them. At the playhead T, as Foxglove draws it:

- Image: the latest image at or before T (the layout's panels do not synchronise), the latest
  annotations of each annotation topic drawn over it, a 16-bit image through the layout's colour
  map between its min and max values;
- 3D: a top view of the followed TF frame (the layout's camera is orthographic and looks down):
  the grid layer, the latest OccupancyGrid and Path, each PoseStamped topic's trajectory so far
  with an arrow at its latest pose, the camera frustum of each CameraInfo topic, and the TF
  frames as small axes, every message placed through the TF tree at T. The view fits what it
  draws (the layout's camera distance is the user's zoom);
- RawMessages: the latest few messages of its topic (objnav decisions as their text);
- Plot: each message path over the whole log, T marked.

A topic the log lacks, or a message that cannot be placed, leaves its part out with a note in
the panel. The picture is a function of the log, T and the layout: the same bytes every time.
"""

from __future__ import annotations

import json
import math
import textwrap
from collections.abc import Iterable, Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from objnav.errors import ObjnavError
from objnav.messages import convert as c
from objnav.messages.errors import MessageError
from objnav.outputs import atomic_path, check_output
from objnav.paths import datasets_dir
from replay.errors import ReplayError
from replay.frame_tree import FrameTree, Matrix, pose_matrix
from replay.jsonify import to_jsonable
from replay.layout import LayoutError, Panel, PanelKind, Rect, load_layout
from replay.reader import LogMessage, LogReader

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NS_PER_S = 1_000_000_000
FIGURE_INCHES = (16.0, 9.0)
DPI = 100
PANEL = "panel"  # the label of a panel's main axes (colour bars and legends have others)
# The bottom strip: which log, and where the playhead is (Foxglove's playback bar).
FOOTER = 0.035
PANEL_PAD = 0.006  # between panels, in figure fractions
TITLE_HEIGHT = 0.03
AXIS_ROOM = (0.025, 0.045)  # left and below each panel's axes: tick labels and axis label
RAW_MESSAGES_SHOWN = 4
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf2_msgs/TFMessage")
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
GRID_TYPE = "nav_msgs/msg/OccupancyGrid"
PATH_TYPE = "nav_msgs/msg/Path"
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
DECISION_TYPE = "objnav_msgs/msg/Decision"
AXIS_COLOURS = ("#e03030", "#30b030", "#3060e0")  # x, y, z as Foxglove draws frame axes
UNKNOWN_CELL = (0.44, 0.54, 0.53)  # the RViz "map" palette Foxglove's map colour mode follows


class ViewError(ReplayError):
    """A picture that cannot be made as asked."""


def default_layout() -> Path:
    return datasets_dir() / "foxglove" / "objnav.json"


@dataclass(frozen=True)
class PanelView:
    panel_id: str
    title: str
    notes: tuple[str, ...]  # what the panel left out, and why


@dataclass(frozen=True)
class View:
    at_s: float  # the playhead, from the log start
    duration_s: float
    panels: tuple[PanelView, ...]
    titles: tuple[str, ...]  # the panels' titles as the figure has them, in layout order


def draw_view(log: Path, *, at_s: float | None = None,
              layout: Path | None = None) -> tuple[Figure, View]:
    """The figure of ``log`` at ``at_s`` seconds from its start (the middle when None), as the
    Foxglove ``layout`` (the shipped one when None) lays it out."""
    layout = layout if layout is not None else default_layout()
    panels = load_layout(layout)
    with LogReader(log) as reader:
        start_ns, end_ns = reader.index.start_ns, reader.index.end_ns
        if not any(t.count for t in reader.topics()):
            raise ViewError(f"{reader.path}: the log holds no messages")
        duration_s = (end_ns - start_ns) / NS_PER_S
        if at_s is None:
            at_ns = start_ns + (end_ns - start_ns) // 2
        elif not 0.0 <= at_s <= duration_s:
            raise ViewError(f"{reader.path}: --at {at_s:g} s is outside the log (0 to "
                            f"{duration_s:.3f} s from its start)")
        else:
            at_ns = start_ns + round(at_s * NS_PER_S)
        try:
            moment = _read_moment(reader, panels, at_ns)
            figure, views = _draw(reader.path, panels, moment)
        except ObjnavError:
            raise
        except (AttributeError, TypeError, KeyError, ValueError) as err:
            # A setting of another shape than Foxglove writes (a number for a topic map ...).
            raise LayoutError(f"{layout}: a panel setting objnav cannot read "
                              f"({type(err).__name__}: {err})") from None
    titles = tuple(ax.get_title(loc="left") for ax in figure.axes if ax.get_label() == PANEL)
    return figure, View((at_ns - start_ns) / NS_PER_S, duration_s, views, titles)


def render_view(log: Path, output: Path, *, at_s: float | None = None,
                layout: Path | None = None, overwrite: bool = False) -> View:
    """:func:`draw_view` written to the PNG ``output`` (checked before the log is read)."""
    layout = layout if layout is not None else default_layout()
    check_output(output, overwrite=overwrite, inputs=[log, layout])
    figure, view = draw_view(log, at_s=at_s, layout=layout)
    with (atomic_path(output, overwrite=overwrite, inputs=[log, layout]) as temporary,
          _default_style()):
        # No software version, no time: the same log, T and layout give the same bytes.
        figure.savefig(temporary, format="png", dpi=DPI, metadata={"Software": None})
    return view


def _default_style() -> AbstractContextManager[None]:
    """Matplotlib's defaults, not the user's matplotlibrc (whose savefig.bbox, fonts or colours
    would change the picture): it depends on its inputs alone."""
    import matplotlib.style

    return matplotlib.style.context("default")


# --- what the log says at T -------------------------------------------------------------------

@dataclass
class _Moment:
    start_ns: int
    at_ns: int
    types: dict[str, str]  # every topic of the log and its type
    tree: FrameTree
    latest: dict[str, LogMessage] = field(default_factory=dict)  # decoded
    history: dict[str, list[LogMessage]] = field(default_factory=dict)  # decoded, up to T
    series: dict[str, list[LogMessage]] = field(default_factory=dict)  # decoded, whole log

    def seconds(self, log_time_ns: int) -> float:
        return (log_time_ns - self.start_ns) / NS_PER_S


def _plot_topic(path: str, types: Mapping[str, str]) -> tuple[str | None, list[str]]:
    """The topic and field names of a Foxglove message path such as ``/cmd_vel.linear.x``
    (the longest topic of the log the path starts with: topic names may hold dots)."""
    best = max((t for t in types if path == t or path.startswith(t + ".")), key=len, default=None)
    if best is None:
        return None, []
    rest = path[len(best) + 1:]
    return best, rest.split(".") if rest else []


def _needs(panels: Iterable[Panel], types: Mapping[str, str]) -> tuple[set[str], set[str],
                                                                          set[str]]:
    """Topics whose latest message, history up to T and whole series the panels draw."""
    latest: set[str] = set()
    history: set[str] = set()
    series: set[str] = set()
    for panel in panels:
        settings = panel.settings
        if panel.kind == PanelKind.IMAGE:
            mode = settings.get("imageMode", {})
            latest.add(_image_topic(settings))
            latest.update(t for t, s in mode.get("annotations", {}).items() if s.get("visible"))
        elif panel.kind == PanelKind.THREE_D:
            for topic, shown in settings.get("topics", {}).items():
                if shown.get("visible"):
                    (history if types.get(topic) == POSE_TYPE else latest).add(topic)
        elif panel.kind == PanelKind.RAW_MESSAGES:
            topic, _ = _plot_topic(str(settings.get("topicPath", "")), types)
            if topic is not None:
                history.add(topic)
        elif panel.kind == PanelKind.PLOT:
            for entry in settings.get("paths", []):
                topic, _ = _plot_topic(str(entry.get("value", "")), types)
                if topic is not None and entry.get("enabled", True):
                    series.add(topic)
    return latest & set(types), history & set(types), series & set(types)


def _read_moment(reader: LogReader, panels: tuple[Panel, ...], at_ns: int) -> _Moment:
    types = {t.topic: t.msgtype for t in reader.topics()}
    latest, history, series = _needs(panels, types)
    tf_topics = {t for t, kind in types.items() if kind in TF_TYPES}
    moment = _Moment(reader.index.start_ns, at_ns, types, FrameTree())
    newest: dict[str, LogMessage] = {}
    for message in reader.raw_messages(latest | history | tf_topics, end_ns=at_ns + 1):
        if message.topic in tf_topics:
            moment.tree.add_message(reader.decode(message))
        if message.topic in history:
            moment.history.setdefault(message.topic, []).append(_decoded(reader, message))
        if message.topic in latest:
            newest[message.topic] = message  # decoded once, below: images are large
    moment.latest = {t: _decoded(reader, m) for t, m in newest.items()}
    for message in reader.raw_messages(series):
        moment.series.setdefault(message.topic, []).append(_decoded(reader, message))
    return moment


def _decoded(reader: LogReader, message: LogMessage) -> LogMessage:
    return LogMessage(message.topic, message.msgtype, message.log_time_ns,
                      message.publish_time_ns, message.sequence, message.channel_id,
                      message.data, reader.decode(message))


# --- the figure -------------------------------------------------------------------------------

def _draw(log: Path, panels: tuple[Panel, ...],
          moment: _Moment) -> tuple[Figure, tuple[PanelView, ...]]:
    from matplotlib.figure import Figure

    views = []
    with _default_style():
        figure = Figure(figsize=FIGURE_INCHES, dpi=DPI, facecolor="#f4f4f6")
        for panel in panels:
            axes = _panel_axes(figure, panel.rect)
            axes.set_title(panel.title, loc="left", fontsize=9, fontweight="bold", pad=4)
            notes = _DRAWERS.get(panel.kind, _draw_unknown)(figure, axes, panel, moment)
            if notes:
                axes.text(0.01, 0.99, "\n".join(notes), transform=axes.transAxes, ha="left",
                          va="top", fontsize=7, color="#8a1c1c", zorder=10,
                          bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "none"})
            views.append(PanelView(panel.panel_id, panel.title, tuple(notes)))
        at_s = moment.seconds(moment.at_ns)
        figure.text(0.005, FOOTER / 2, f"{log.name} at {at_s:.3f} s from its start (log time "
                    f"{moment.at_ns // NS_PER_S}.{moment.at_ns % NS_PER_S:09d}); objnav's "
                    "rendering of the Foxglove layout's panels", fontsize=8, va="center")
    return figure, tuple(views)


def _panel_axes(figure: Any, rect: Rect) -> Any:
    height = 1.0 - FOOTER
    left = rect.left + PANEL_PAD + AXIS_ROOM[0]
    bottom = FOOTER + rect.bottom * height + PANEL_PAD + AXIS_ROOM[1]
    width = rect.width - 2 * PANEL_PAD - AXIS_ROOM[0]
    top = FOOTER + (rect.bottom + rect.height) * height - PANEL_PAD - TITLE_HEIGHT
    axes = figure.add_axes((left, bottom, max(width, 0.01), max(top - bottom, 0.01)),
                           label=PANEL)
    axes.tick_params(labelsize=6)
    return axes


def _no_ticks(axes: Any) -> None:
    axes.set_xticks([])
    axes.set_yticks([])


def _missing(moment: _Moment, topic: str) -> str | None:
    """Why ``topic`` has nothing to draw at T, or None."""
    if topic not in moment.types:
        return f"no {topic} in the log"
    if topic not in moment.latest and topic not in moment.history:
        return f"no {topic} message up to {moment.seconds(moment.at_ns):.2f} s"
    return None


# --- Image ------------------------------------------------------------------------------------

def _draw_image(figure: Any, axes: Any, panel: Panel, moment: _Moment) -> list[str]:
    _no_ticks(axes)
    axes.set_facecolor("#202020")
    mode = panel.settings.get("imageMode", {})
    topic = _image_topic(panel.settings)
    why = _missing(moment, topic) if topic else "no image topic in the layout"
    if why is not None:
        return [why]
    msg = moment.latest[topic].message
    try:
        pixels = c.image_from_msg(msg)
    except MessageError as err:
        return [f"{topic}: {err}"]
    encoding = str(msg.encoding)
    notes: list[str] = []
    if pixels.ndim == 3:
        axes.imshow(pixels[:, :, ::-1] if encoding == c.ImageEncoding.BGR8 else pixels,
                    interpolation="nearest")
    else:
        low = float(mode.get("minValue", 0.0))
        high = float(mode.get("maxValue", float(np.max(pixels)) or 1.0))
        colour_map = str(mode.get("colorMap", "turbo")) if mode.get("colorMode") == "colormap" \
            else "gray"
        shown = axes.imshow(pixels, cmap=colour_map, vmin=low, vmax=high,
                            interpolation="nearest")
        bar = figure.colorbar(shown, ax=axes, fraction=0.04, pad=0.01)
        bar.ax.tick_params(labelsize=6)
        if encoding in (c.ImageEncoding.TYPE_16UC1, c.ImageEncoding.MONO16):
            # objnav's depth is millimetres; the bar reads in metres.
            bar.ax.yaxis.set_major_formatter(lambda value, _: f"{value / 1000:g}")
            bar.set_label("depth (m)", fontsize=7)
    stamp = moment.seconds(moment.latest[topic].log_time_ns)
    axes.set_xlabel(f"{topic} {pixels.shape[1]}x{pixels.shape[0]} {encoding}, at {stamp:.2f} s",
                    fontsize=7)
    for drawn, shown in mode.get("annotations", {}).items():
        if not shown.get("visible"):
            continue
        why = _missing(moment, drawn)
        if why is not None:
            notes.append(why)
            continue
        _draw_annotations(figure, axes, moment.latest[drawn].message, pixels.shape[1])
    # The image's own bounds: annotations reaching past its edges are cut there, as in Foxglove.
    axes.set_xlim(-0.5, pixels.shape[1] - 0.5)
    axes.set_ylim(pixels.shape[0] - 0.5, -0.5)
    return notes


def _image_topic(settings: Mapping[str, Any]) -> str:
    """The topic of an Image panel (older Foxglove layouts name it ``cameraTopic``)."""
    return str(settings.get("imageMode", {}).get("imageTopic") or settings.get("cameraTopic", ""))


def _rgba(colour: Any) -> tuple[float, float, float, float]:
    return (float(colour.r), float(colour.g), float(colour.b), float(colour.a))


def _draw_annotations(figure: Any, axes: Any, msg: Any, image_width: int) -> None:
    """foxglove_msgs/ImageAnnotations, sized in image pixels as Foxglove sizes them."""
    box_width_in = axes.get_position().width * figure.get_figwidth()
    points_per_pixel = box_width_in * 72.0 / image_width
    for shape in msg.points:
        xs = [float(p.x) for p in shape.points]
        ys = [float(p.y) for p in shape.points]
        if shape.type == shape.LINE_LOOP and xs:
            xs.append(xs[0])
            ys.append(ys[0])
        if shape.type == shape.POINTS:
            axes.scatter(xs, ys, s=(float(shape.thickness) * points_per_pixel) ** 2,
                         color=[_rgba(shape.outline_color)])
        else:
            axes.plot(xs, ys, color=_rgba(shape.outline_color),
                      linewidth=float(shape.thickness) * points_per_pixel)
    for circle in msg.circles:
        from matplotlib.patches import Circle

        axes.add_patch(Circle((float(circle.position.x), float(circle.position.y)),
                              float(circle.diameter) / 2, fill=False,
                              edgecolor=_rgba(circle.outline_color),
                              linewidth=float(circle.thickness) * points_per_pixel))
    for text in msg.texts:
        # The text's position is its bottom-left corner.
        axes.text(float(text.position.x), float(text.position.y), str(text.text), ha="left",
                  va="bottom", color=_rgba(text.text_color),
                  fontsize=max(float(text.font_size) * points_per_pixel, 4.0), clip_on=True,
                  bbox={"facecolor": _rgba(text.background_color), "edgecolor": "none",
                        "pad": 1.0})


# --- 3D ---------------------------------------------------------------------------------------

@dataclass
class _Extent:
    xs: list[float] = field(default_factory=list)
    ys: list[float] = field(default_factory=list)

    def add(self, xs: Iterable[float], ys: Iterable[float]) -> None:
        self.xs.extend(xs)
        self.ys.extend(ys)


def _place(moment: _Moment, follow: str, frame_id: str, what: str,
           notes: list[str]) -> Matrix | None:
    placed = moment.tree.lookup(follow, frame_id)
    if placed is None:
        notes.append(f"{what}: no TF from {follow!r} to frame {frame_id!r}; left out")
    return placed


def _draw_scene(figure: Any, axes: Any, panel: Panel, moment: _Moment) -> list[str]:
    settings = panel.settings
    follow = str(settings.get("followTf", "map"))
    notes: list[str] = []
    extent = _Extent()
    axes.set_facecolor("#15171c")
    grid = settings.get("layers", {}).get("grid")
    if isinstance(grid, dict) and grid.get("visible", True):
        _draw_grid_layer(axes, grid)
    for topic, shown in settings.get("topics", {}).items():
        if not shown.get("visible"):
            continue
        why = _missing(moment, topic)
        if why is not None:
            notes.append(why)
            continue
        kind = moment.types[topic]
        if kind == GRID_TYPE:
            _draw_occupancy(axes, moment, follow, topic, shown, notes, extent)
        elif kind == PATH_TYPE:
            _draw_path(axes, moment, follow, topic, shown, notes, extent)
        elif kind == POSE_TYPE:
            _draw_poses(axes, moment, follow, topic, shown, notes, extent)
        elif kind == CAMERA_INFO_TYPE:
            _draw_frustum(axes, moment, follow, topic, shown, notes, extent)
        else:
            notes.append(f"{topic}: {kind} is not drawn here")
    transforms = settings.get("scene", {}).get("transforms", {})
    _draw_frames(axes, moment, follow, float(transforms.get("axisScale", 0.4)),
                 bool(transforms.get("showLabel", True)), extent)
    if not moment.tree.frames():
        notes.append("no TF in the log: the frames are not drawn")
    _fit(figure, axes, extent)
    axes.set_xlabel(f"x (m, frame {follow})", fontsize=7)
    axes.set_ylabel("y (m)", fontsize=7)
    handles, _ = axes.get_legend_handles_labels()
    if handles:
        legend = axes.legend(loc="lower right", fontsize=7, framealpha=0.85)
        legend.set_zorder(11)
    return notes


def _fit(figure: Any, axes: Any, extent: _Extent, margin: float = 0.5) -> None:
    """Limits around what was drawn, widened to the panel's shape: metres equal on both axes."""
    x0, x1 = (min(extent.xs), max(extent.xs)) if extent.xs else (-5.0, 5.0)
    y0, y1 = (min(extent.ys), max(extent.ys)) if extent.ys else (-5.0, 5.0)
    x0, x1, y0, y1 = x0 - margin, x1 + margin, y0 - margin, y1 + margin
    box = axes.get_position(original=True)
    shape = (box.width * figure.get_figwidth()) / (box.height * figure.get_figheight())
    if (x1 - x0) / (y1 - y0) < shape:
        grow = ((y1 - y0) * shape - (x1 - x0)) / 2
        x0, x1 = x0 - grow, x1 + grow
    else:
        grow = ((x1 - x0) / shape - (y1 - y0)) / 2
        y0, y1 = y0 - grow, y1 + grow
    axes.set_xlim(x0, x1)
    axes.set_ylim(y0, y1)
    axes.set_aspect("equal", adjustable="box")


def _draw_grid_layer(axes: Any, grid: Mapping[str, Any]) -> None:
    size = float(grid.get("size", 10.0))
    divisions = max(int(grid.get("divisions", 10)), 1)
    x0, y0 = (float(v) for v in grid.get("position", [0.0, 0.0, 0.0])[:2])
    colour = str(grid.get("color", "#248eff40"))
    for k in range(divisions + 1):
        offset = -size / 2 + k * size / divisions
        axes.plot([x0 + offset] * 2, [y0 - size / 2, y0 + size / 2], color=colour,
                  linewidth=0.6, zorder=0)
        axes.plot([x0 - size / 2, x0 + size / 2], [y0 + offset] * 2, color=colour,
                  linewidth=0.6, zorder=0)


def _planar(matrix: Matrix) -> tuple[float, float, float]:
    """x, y and heading of a pose seen from above."""
    return float(matrix[0, 3]), float(matrix[1, 3]), math.atan2(matrix[1, 0], matrix[0, 0])


def _draw_occupancy(axes: Any, moment: _Moment, follow: str, topic: str,
                    shown: Mapping[str, Any], notes: list[str], extent: _Extent) -> None:
    from matplotlib.transforms import Affine2D

    grid = c.grid_from_msg(moment.latest[topic].message)
    placed = _place(moment, follow, grid.frame_id, topic, notes)
    if placed is None:
        return
    origin = placed @ pose_matrix(grid.origin)
    x, y, heading = _planar(origin)
    rows, cols = grid.cells.shape
    cells = grid.cells.astype(np.float64)
    image = np.empty((rows, cols, 3))
    image[...] = (1.0 - np.clip(cells, 0, 100) / 100.0)[..., None]
    image[grid.cells < 0] = UNKNOWN_CELL
    width, height = cols * grid.resolution, rows * grid.resolution
    drawn = axes.imshow(image, origin="lower", extent=(0.0, width, 0.0, height),
                        interpolation="nearest", alpha=float(shown.get("alpha", 1.0)), zorder=1)
    drawn.set_transform(Affine2D().rotate(heading).translate(x, y) + axes.transData)
    corners = np.array([[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]])
    turn = np.array([[math.cos(heading), -math.sin(heading)],
                     [math.sin(heading), math.cos(heading)]])
    placed_corners = corners @ turn.T + (x, y)
    extent.add(placed_corners[:, 0], placed_corners[:, 1])


def _draw_path(axes: Any, moment: _Moment, follow: str, topic: str, shown: Mapping[str, Any],
               notes: list[str], extent: _Extent) -> None:
    msg = moment.latest[topic].message
    placed = _place(moment, follow, str(msg.header.frame_id), topic, notes)
    if placed is None:
        return
    points = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z, 1.0]
                       for p in msg.poses]).reshape(-1, 4) @ placed.T
    colour = (shown.get("gradient") or ["#2ca02cff"])[0]
    if len(points) == 0:
        notes.append(f"{topic}: the latest path is empty")
        return
    axes.plot(points[:, 0], points[:, 1], color=colour, linewidth=2.0, zorder=4,
              label=f"{topic} (latest)")
    extent.add(points[:, 0], points[:, 1])


def _draw_poses(axes: Any, moment: _Moment, follow: str, topic: str, shown: Mapping[str, Any],
                notes: list[str], extent: _Extent) -> None:
    placed_cache: dict[str, Matrix | None] = {}
    xs, ys = [], []
    last: Matrix | None = None
    for message in moment.history[topic]:
        frame_id = str(message.message.header.frame_id)
        if frame_id not in placed_cache:
            placed_cache[frame_id] = _place(moment, follow, frame_id, topic, notes)
        placed = placed_cache[frame_id]
        if placed is None:
            continue
        last = placed @ pose_matrix(c.pose_from_msg(message.message.pose))
        xs.append(float(last[0, 3]))
        ys.append(float(last[1, 3]))
    if last is None:
        return
    colour = str(shown.get("color", "#1f77b4ff"))
    axes.plot(xs, ys, color=colour, linewidth=1.4, zorder=5, label=f"{topic} so far")
    x, y, heading = _planar(last)
    length = float((shown.get("arrowScale") or [0.4])[0])
    axes.arrow(x, y, length * math.cos(heading), length * math.sin(heading), color=colour,
               width=length * 0.1, head_width=length * 0.35, length_includes_head=True,
               zorder=6)
    extent.add(xs, ys)


def _draw_frustum(axes: Any, moment: _Moment, follow: str, topic: str,
                  shown: Mapping[str, Any], notes: list[str], extent: _Extent) -> None:
    msg = moment.latest[topic].message
    placed = _place(moment, follow, str(msg.header.frame_id), f"{topic} frustum", notes)
    if placed is None:
        return
    camera = c.camera_info_from_msg(msg)
    if camera.fx <= 0 or camera.fy <= 0:
        notes.append(f"{topic}: no focal length; no frustum")
        return
    depth = float(shown.get("distance", 1.0))
    corners = [((u - camera.cx) / camera.fx * depth, (v - camera.cy) / camera.fy * depth, depth)
               for u, v in ((0, 0), (camera.width, 0), (camera.width, camera.height),
                            (0, camera.height))]
    points = np.array([[0.0, 0.0, 0.0, 1.0], *([*p, 1.0] for p in corners)]) @ placed.T
    colour = str(shown.get("color", "#7c6bffff"))
    # One line: the four edges from the apex (the camera), NaN between them, then the rim.
    gap = np.full(4, np.nan)
    apex, rim = points[0], points[1:]
    strokes = [row for corner in rim for row in (apex, corner, gap)]
    line = np.vstack([*strokes, rim, rim[:1]])
    axes.plot(line[:, 0], line[:, 1], color=colour, linewidth=1.0, zorder=7,
              label=f"{topic} frustum ({depth:g} m)")
    extent.add(points[:, 0], points[:, 1])


def _draw_frames(axes: Any, moment: _Moment, follow: str, scale: float, labels: bool,
                 extent: _Extent) -> None:
    for frame in moment.tree.frames():
        placed = moment.tree.lookup(follow, frame)
        if placed is None:
            continue
        x, y = float(placed[0, 3]), float(placed[1, 3])
        for axis in range(3):
            dx, dy = placed[0, axis] * scale, placed[1, axis] * scale
            if math.hypot(dx, dy) > 0.05 * scale:  # an axis pointing up or down is a dot
                axes.plot([x, x + dx], [y, y + dy], color=AXIS_COLOURS[axis], linewidth=1.0,
                          zorder=8)
        if labels:
            axes.text(x, y, f" {frame}", fontsize=6, color="#e8e8e8", zorder=9, ha="left",
                      va="top")
        extent.add([x], [y])


# --- RawMessages ------------------------------------------------------------------------------

def _draw_raw_messages(figure: Any, axes: Any, panel: Panel, moment: _Moment) -> list[str]:
    _no_ticks(axes)
    axes.set_facecolor("white")
    path = str(panel.settings.get("topicPath", ""))
    topic, fields = _plot_topic(path, moment.types)
    if topic is None:
        return [f"no {path or 'topic'} in the log"]
    why = _missing(moment, topic)
    if why is not None:
        return [why]
    shown = moment.history[topic][-RAW_MESSAGES_SHOWN:]
    width_in = axes.get_position().width * figure.get_figwidth()
    columns = max(int(width_in * 72 / (7 * 0.6)), 20)  # monospace 7 pt
    blocks = []
    for message in reversed(shown):
        head = f"{moment.seconds(message.log_time_ns):8.2f} s"
        value = _field(message.message, fields)
        if message.msgtype == DECISION_TYPE and not fields:
            text = f"{head}  {_decision_text(c.decision_from_msg(message.message))}"
        else:
            text = f"{head}  {json.dumps(to_jsonable(value, 8), allow_nan=True)}"
        blocks.append(textwrap.fill(text, columns, subsequent_indent=" " * 12))
    line_height = 7 * 1.25 / 72 / (axes.get_position().height * figure.get_figheight())
    y = 0.97
    for k, block in enumerate(blocks):
        lines = block.count("\n") + 1
        if k and y - lines * line_height < 0.0:
            break  # the older ones do not fit
        axes.text(0.01, y, block, transform=axes.transAxes, ha="left", va="top", fontsize=7,
                  family="monospace", color="#111111" if k == 0 else "#777777")
        y -= (lines + 0.6) * line_height
    count = f"the latest {len(shown)} {topic} messages" if len(shown) > 1 else \
        f"the one {topic} message"
    axes.set_xlabel(f"{count} up to {moment.seconds(moment.at_ns):.2f} s, newest first",
                    fontsize=7)
    return []


def _field(msg: Any, fields: list[str]) -> Any:
    value = msg
    for name in fields:
        value = getattr(value, name, None)
    return value


def _decision_text(decision: c.Decision) -> str:
    parts = [f"#{decision.sequence} {decision.mode.name.lower()} ({decision.strategy}, "
             f"target {decision.target})"]
    if decision.chosen_class:
        parts.append(f"chose {decision.chosen_class} {decision.chosen_score:.2f}")
    if decision.goal is not None:
        x, y, _ = decision.goal.position
        parts.append(f"goal ({x:.2f}, {y:.2f}) in {decision.frame_id}")
    if decision.reason:
        parts.append(decision.reason)
    return "; ".join(parts)


# --- Plot -------------------------------------------------------------------------------------

def _draw_plot(figure: Any, axes: Any, panel: Panel, moment: _Moment) -> list[str]:
    notes: list[str] = []
    for entry in panel.settings.get("paths", []):
        if not entry.get("enabled", True):
            continue
        path = str(entry.get("value", ""))
        topic, fields = _plot_topic(path, moment.types)
        if topic is None:
            # Topic names may hold dots; the path's first part is what the user will look for.
            missing = f"no {path.split('.')[0] or path} in the log"
            if missing not in notes:
                notes.append(missing)
            continue
        by_header = entry.get("timestampMethod") == "headerStamp"
        times, values = [], []
        for message in moment.series.get(topic, []):
            value = _field(message.message, fields)
            if isinstance(value, int | float) and not isinstance(value, bool):
                stamp = (c.time_from_msg(message.message.header.stamp) if by_header
                         else message.log_time_ns)
                times.append(moment.seconds(stamp))
                values.append(float(value))
        if not values:
            notes.append(f"{path}: no numbers")
            continue
        axes.plot(times, values, linewidth=1.0, label=str(entry.get("label") or path))
    axes.axvline(moment.seconds(moment.at_ns), color="#d62728", linewidth=0.8, linestyle="--")
    axes.set_xlabel("s from the log start (dashed: the picture's time)", fontsize=7)
    axes.grid(True, linewidth=0.3)
    if panel.settings.get("showLegend", True) and axes.get_legend_handles_labels()[0]:
        axes.legend(fontsize=7, loc="upper right", framealpha=0.85)
    return notes


def _draw_unknown(figure: Any, axes: Any, panel: Panel, moment: _Moment) -> list[str]:
    _no_ticks(axes)
    return [f"a {panel.kind} panel: not drawn by objnav"]


class PanelDrawer(Protocol):
    def __call__(self, figure: Any, axes: Any, panel: Panel, moment: _Moment) -> list[str]:
        """Draw ``panel`` into ``axes``; what it left out, as notes."""
        ...


_DRAWERS: dict[str, PanelDrawer] = {
    PanelKind.IMAGE: _draw_image,
    PanelKind.THREE_D: _draw_scene,
    PanelKind.RAW_MESSAGES: _draw_raw_messages,
    PanelKind.PLOT: _draw_plot,
}

__all__ = ["PanelView", "View", "ViewError", "default_layout", "draw_view", "render_view"]
