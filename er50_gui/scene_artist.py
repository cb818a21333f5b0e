"""The 3D view's matplotlib artists, created once and updated in place (no Tk here).

A full redraw of a 3D axes (panes, grid, ticks) costs tens of milliseconds;
during motion only the robot, the path, the trace and the frames change. So
those artists are *animated* and blitted (the matplotlib blitting recipe): a
full draw saves the static background, and each frame restores it, draws the
moving artists and blits, in a few milliseconds. Rotating or resizing the
view triggers a full draw, which saves a new background. Any canvas with
``copy_from_bbox``/``restore_region``/``blit`` works: Tk's in the window, Agg's
in the benchmark.
"""

from __future__ import annotations

import time

import numpy as np

from er50_gui.scene import frame_segments, robot_picture, view_limits

AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")


class SceneArtist:
    def __init__(self, figure):
        self.figure = figure
        self.axes = figure.add_subplot(111, projection="3d")
        self.model = None
        self.canvas = None
        self.frame_times: list[float] = []  # the last 200 frames [s]
        self.frames_drawn = 0
        self._frame_length = 0.2
        self._background = None
        self._animated = []

    def attach(self, canvas) -> None:
        """Draw on ``canvas`` (the figure's); a full draw there saves the background."""
        self.canvas = canvas
        canvas.mpl_connect("draw_event", self._saved_background)

    def _saved_background(self, _event) -> None:
        self._background = self.canvas.copy_from_bbox(self.figure.bbox)
        self._draw_animated()
        self.note_drawn()

    def _draw_animated(self) -> None:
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
        centre, half = view_limits(model)
        self._frame_length = half * 0.15
        for set_lim, c in zip((axes.set_xlim, axes.set_ylim, axes.set_zlim), centre, strict=True):
            set_lim(c - half, c + half)
        axes.set_box_aspect((1, 1, 1))
        axes.set_xlabel("X [m]")
        axes.set_ylabel("Y [m]")
        axes.set_zlabel("Z [m]")
        axes.set_title(model.name, fontsize=9, y=0.97)
        axes.tick_params(labelsize=7)
        empty = ([], [], [])
        (self.links,) = axes.plot(*empty, "-o", color="0.25", lw=4, ms=5, label="links")
        (self.path,) = axes.plot(*empty, "--", color="tab:orange", lw=1.2, label="planned path")
        (self.trace,) = axes.plot(*empty, "-", color="tab:purple", lw=1.5, label="TCP trace")
        (self.reachable,) = axes.plot(*empty, "o", color="tab:green", ms=3, label="waypoints")
        (self.unreachable,) = axes.plot(*empty, "x", color="red", ms=8, mew=2,
                                        label="unreachable")
        self.tcp_axes = [axes.plot(*empty, color=c, lw=2)[0] for c in AXIS_COLOURS]
        self.base_axes = [axes.plot(*empty, color=c, lw=1)[0] for c in AXIS_COLOURS]
        # Every intermediate frame's axes, one artist per colour (NaN breaks between frames).
        self.joint_axes = [axes.plot(*empty, color=c, lw=0.8, alpha=0.8)[0]
                           for c in AXIS_COLOURS]
        self.target_axes = [axes.plot(*empty, color=c, lw=2.5, ls="--")[0] for c in AXIS_COLOURS]
        (self.target_mark,) = axes.plot(*empty, "*", color="black", ms=11, label="target")
        axes.legend(loc="upper left", fontsize=7, framealpha=0.6)
        self._set_frame(self.base_axes, model.spec.base)
        self._animated = [self.links, self.path, self.trace, self.reachable, self.unreachable,
                          self.target_mark, *self.tcp_axes, *self.target_axes,
                          *self.joint_axes]
        for artist in self._animated:
            artist.set_animated(True)
        self._background = None

    def update(self, q, *, target=None, path=None, trace=None, waypoints=None,
               reachable=None) -> None:
        """Move every artist; arrays in metres, ``target`` (4, 4) or (3,)."""
        picture = robot_picture(self.model, q)
        _set_line(self.links, picture.points)
        inner = picture.frames[1:-1]
        for axis, line in enumerate(self.joint_axes):
            segments = [frame_segments(f, 0.4 * self._frame_length)[axis] for f in inner]
            gaps = [np.full((1, 3), np.nan)] * len(segments)
            pieces = [p for pair in zip(segments, gaps, strict=True) for p in pair]
            _set_line(line, np.concatenate(pieces) if pieces else None)
        self._set_frame(self.tcp_axes, picture.tcp)
        if target is None:
            self._set_frame(self.target_axes, None)
            _set_line(self.target_mark, None)
        else:
            target = np.asarray(target, float)
            if target.shape == (3,):
                frame = np.eye(4)
                frame[:3, 3] = target
                target = frame
            self._set_frame(self.target_axes, target)
            _set_line(self.target_mark, target[None, :3, 3])
        _set_line(self.path, path)
        _set_line(self.trace, trace)
        if waypoints is None or len(waypoints) == 0:
            _set_line(self.reachable, None)
            _set_line(self.unreachable, None)
        else:
            waypoints = np.asarray(waypoints, float)
            ok = np.ones(len(waypoints), bool) if reachable is None else np.asarray(reachable)
            _set_line(self.reachable, waypoints[ok])
            _set_line(self.unreachable, waypoints[~ok])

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

    def _set_frame(self, lines, transform) -> None:
        if transform is None:
            for line in lines:
                _set_line(line, None)
            return
        for line, segment in zip(lines, frame_segments(transform, self._frame_length),
                                 strict=True):
            _set_line(line, segment)


def _set_line(line, points) -> None:
    if points is None or len(points) == 0:
        line.set_data_3d([], [], [])
        return
    points = np.asarray(points, float)
    line.set_data_3d(points[:, 0], points[:, 1], points[:, 2])
