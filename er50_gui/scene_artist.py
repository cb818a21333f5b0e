"""The 3D view's matplotlib artists, created once and updated in place (no Tk here).

The view is in millimetres, as everything the operator sees; the callers give
metres (:meth:`SceneArtist.update`), converted here.

A full redraw of a 3D axes (panes, grid, ticks) costs about 120 ms on the idle machine,
so a frame during a motion redraws only what moves (the matplotlib blitting recipe): a
full draw saves the background, which holds what changes only with a path file or a
sensor (the panes, the base frame, the waypoints), and each frame restores it, draws the
*animated* artists and blits. The sensors' marks (the touches found, the work objects as
they corrected them: :mod:`er50_gui.controllers.sensors`) are static too. Six artists
are animated: the links, the TCP trace, one collection with the axes of every joint
frame and the TCP, the target (its mark and its axes, which change with every Solve) and
the planned path. The path is animated because a new plan comes as a held motion (a jog,
a T1 move) starts: a full draw then (0.3-0.7 s on a loaded 2-core machine) would hold up
the window's loop, and its deadman heartbeat, just when the operator holds the key (a
10,000-point path adds about 2 ms to a 4.4 ms blitted frame). A new path file or sensor
mark makes the next frame a full draw, which saves a new background; so do rotating and
resizing the view. Any canvas with ``copy_from_bbox``/``restore_region``/``blit`` works:
Tk's in the window, Agg's in the benchmark and the tests.
"""

from __future__ import annotations

import time

import numpy as np
from mpl_toolkits.mplot3d.art3d import Line3DCollection

from er50_gui.scene import frame_segments, robot_picture, view_limits
from units import m_to_mm

AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")
JOINT_FRAME_WIDTH = 0.8
TCP_FRAME_WIDTH = 2.0


class SceneArtist:
    def __init__(self, figure):
        self.figure = figure
        self.axes = figure.add_subplot(111, projection="3d")
        self.model = None
        self.canvas = None
        self.frame_times: list[float] = []  # the last 200 frames [s]
        self.frames_drawn = 0
        self.full_draws = 0  # frames that redrew the background too
        self._frame_length = 200.0  # [mm]
        self._background = None
        self._animated = []
        self.frame_lines = self.target_axes = None  # collections: projected before drawing
        self._static_key = None

    def attach(self, canvas) -> None:
        """Draw on ``canvas`` (the figure's); a full draw there saves the background."""
        self.canvas = canvas
        canvas.mpl_connect("draw_event", self._saved_background)

    def _saved_background(self, _event) -> None:
        self._background = self.canvas.copy_from_bbox(self.figure.bbox)
        self.full_draws += 1
        self._draw_animated()
        self.note_drawn()

    def _draw_animated(self) -> None:
        for collection in (self.frame_lines, self.target_axes):
            if collection is not None:  # collections are projected by the axes' draw only
                collection.do_3d_projection()
        for artist in self._animated:
            self.axes.draw_artist(artist)

    def draw(self) -> None:
        """Show the artists' current data: blit over the background, or a full draw first."""
        if self._background is None:
            self.canvas.draw()  # calls _saved_background
            return
        self.canvas.restore_region(self._background)
        self._draw_animated()
        self.canvas.blit(self.figure.bbox)
        self.note_drawn()

    def set_robot(self, model) -> None:
        """Start over for a robot: limits, labels and empty artists."""
        axes = self.axes
        axes.clear()
        self.model = model
        centre_m, half_m = view_limits(model)
        centre, half = m_to_mm(centre_m), float(m_to_mm(half_m))
        self._frame_length = half * 0.15
        for set_lim, c in zip((axes.set_xlim, axes.set_ylim, axes.set_zlim), centre, strict=True):
            set_lim(c - half, c + half)
        axes.set_box_aspect((1, 1, 1))
        axes.set_xlabel("X [mm]")
        axes.set_ylabel("Y [mm]")
        axes.set_zlabel("Z [mm]")
        axes.set_title(model.name, fontsize=9, y=0.97)
        axes.tick_params(labelsize=7)
        empty = ([], [], [])
        # Static: drawn into the background.
        (self.reachable,) = axes.plot(*empty, "o", color="tab:green", ms=3, label="waypoints")
        (self.unreachable,) = axes.plot(*empty, "x", color="red", ms=8, mew=2,
                                        label="unreachable")
        self.base_axes = [axes.plot(*empty, color=c, lw=1)[0] for c in AXIS_COLOURS]
        (self.found_points,) = axes.plot(*empty, "D", color="tab:cyan", mec="black", ms=6,
                                         label="touches found")
        self.sensed_frames = Line3DCollection(np.zeros((0, 2, 3)), linewidths=1.5)
        axes.add_collection3d(self.sensed_frames, autolim=False)
        # Animated: redrawn every frame.
        (self.path,) = axes.plot(*empty, "--", color="tab:orange", lw=1.2, label="planned path")
        (self.target_mark,) = axes.plot(*empty, "*", color="black", ms=11, label="target")
        self.target_axes = Line3DCollection(np.zeros((0, 2, 3)), colors=list(AXIS_COLOURS),
                                            linewidths=2.5, linestyles="--")
        axes.add_collection3d(self.target_axes, autolim=False)
        (self.links,) = axes.plot(*empty, "-o", color="0.25", lw=4, ms=5, label="links")
        (self.trace,) = axes.plot(*empty, "-", color="tab:purple", lw=1.5, label="TCP as executed")
        inner = len(robot_picture(model, model.home).frames) - 2  # between base and TCP
        self.frame_lines = Line3DCollection(
            np.zeros((3 * (inner + 1), 2, 3)), colors=list(AXIS_COLOURS) * (inner + 1),
            linewidths=[JOINT_FRAME_WIDTH] * 3 * inner + [TCP_FRAME_WIDTH] * 3)
        axes.add_collection3d(self.frame_lines, autolim=False)
        axes.legend(loc="upper left", fontsize=7, framealpha=0.6)
        self._set_frame(self.base_axes, model.spec.base)
        self._animated = [self.path, self.links, self.trace, self.frame_lines,
                          self.target_mark, self.target_axes]
        for artist in self._animated:
            artist.set_animated(True)
        self._background = None
        self._static_key = None

    def update(self, q, *, target=None, path=None, trace=None, waypoints=None,
               reachable=None, marks=None) -> None:
        """Move every artist; arrays in metres, ``target`` (4, 4) or (3,); ``marks``: the
        sensors' (:class:`er50_gui.controllers.sensors.Marks`), or None."""
        picture = robot_picture(self.model, q)
        _set_line(self.links, picture.points)
        _set_line(self.trace, trace)
        _set_line(self.path, path)
        tcp = _in_mm(picture.tcp)
        frames = [_in_mm(f) for f in picture.frames[1:-1]]
        self.frame_lines.set_segments(np.concatenate(
            [frame_segments(f, 0.4 * self._frame_length) for f in frames]
            + [frame_segments(tcp, self._frame_length)]))
        self._set_target(target)
        points = None if marks is None else marks.points
        frames = None if marks is None or not marks.frames else np.array(marks.frames)
        key = tuple(None if value is None else np.asarray(value, float).tobytes()
                    for value in (waypoints, reachable, points, frames))
        if key != self._static_key:
            self._static_key = key
            self._set_static(waypoints, reachable)
            self._set_marks(points, frames)
            self._background = None  # the next draw is a full one: a new background

    def note_drawn(self, now_s: float | None = None) -> None:
        """Record one drawn frame (for the frames-per-second figure)."""
        self.frames_drawn += 1
        self.frame_times.append(time.perf_counter() if now_s is None else now_s)
        del self.frame_times[:-200]

    def fps(self, window_s: float = 1.0) -> float | None:
        times = self.frame_times
        if len(times) < 2:
            return None
        recent = [t for t in times if t >= times[-1] - window_s]
        if len(recent) < 2 or recent[-1] == recent[0]:
            return None
        return (len(recent) - 1) / (recent[-1] - recent[0])

    def _set_target(self, target) -> None:
        if target is None:
            self.target_axes.set_segments(np.zeros((0, 2, 3)))
            _set_line(self.target_mark, None)
            return
        target = np.asarray(target, float)
        if target.shape == (3,):
            frame = np.eye(4)
            frame[:3, 3] = target
            target = frame
        self.target_axes.set_segments(frame_segments(_in_mm(target), self._frame_length))
        _set_line(self.target_mark, target[None, :3, 3])

    def _set_static(self, waypoints, reachable) -> None:
        if waypoints is None or len(waypoints) == 0:
            _set_line(self.reachable, None)
            _set_line(self.unreachable, None)
        else:
            waypoints = np.asarray(waypoints, float)
            ok = np.ones(len(waypoints), bool) if reachable is None else np.asarray(reachable)
            _set_line(self.reachable, waypoints[ok])
            _set_line(self.unreachable, waypoints[~ok])

    def _set_marks(self, points, frames) -> None:
        """The touches found (points [m]) and the corrected work objects (frames [m])."""
        _set_line(self.found_points, points)
        frames = () if frames is None else frames
        # (3 k, 2, 3) [mm]: the collection keeps only their projection once drawn
        self.sensed_segments = np.concatenate(
            [frame_segments(_in_mm(f), self._frame_length) for f in frames]) \
            if len(frames) else np.zeros((0, 2, 3))
        self.sensed_frames.set_segments(self.sensed_segments)
        self.sensed_frames.set_color(list(AXIS_COLOURS) * len(frames))

    def _set_frame(self, lines, transform) -> None:
        """Three lines for a frame's axes; ``transform`` world -> frame [m], or None."""
        if transform is None:
            for line in lines:
                _set_line(line, None)
            return
        for line, segment in zip(lines, frame_segments(_in_mm(transform), self._frame_length),
                                 strict=True):
            line.set_data_3d(segment[:, 0], segment[:, 1], segment[:, 2])


def _in_mm(transform) -> np.ndarray:
    """A transform [m] with its translation in millimetres."""
    converted = np.array(transform, dtype=float)
    converted[:3, 3] = m_to_mm(converted[:3, 3])
    return converted


def _set_line(line, points) -> None:
    """A line through points given in metres (None or empty: nothing)."""
    if points is None or len(points) == 0:
        line.set_data_3d([], [], [])
        return
    points = m_to_mm(points)
    line.set_data_3d(points[:, 0], points[:, 1], points[:, 2])
