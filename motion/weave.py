"""Weaving: the TCP oscillates across the seam while it travels along it.

The pattern is a function of one coordinate u: the time [s] with ``freq`` (a cycle
of 1 / freq), or the distance travelled along the programmed seam [m] with
``length`` (a cycle of ``length``), so that a weave by length keeps its pitch
whatever the override or a slow-down does to the path speed (as RAPID's
weavedata). Its lateral offset is ``fade(u) * (bias + width / 2 * unit(u))`` along
the weave direction (:meth:`Weave.directions`); it fades in and out (a smoothstep
over :data:`FADE_S`, or by length over :data:`FADE_CYCLES` of a cycle) so that the
motion starts and ends on the seam at rest.

One cycle, from the centre line going right: a crossing to the right edge (+1),
``dwell_right``, a crossing back, ``dwell_centre``, a crossing to the left edge (-1),
``dwell_left``, a crossing back, ``dwell_centre`` (dwells in seconds by time, in
metres of seam by length). Shapes: ``zigzag`` crosses at a constant lateral speed
(reached and left within a quarter of each crossing: a step in the lateral speed
would be a step in the joints'), passing the centre line without stopping unless
it dwells there; ``sine`` is the zigzag seen through sin(pi/2 x); ``triangle``
crosses as zigzag does but stops on the centre line (the root of the weld) as at
the edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FADE_S = 0.25
FADE_CYCLES = 0.5


@dataclass(frozen=True)
class Weave:
    shape: str  # zigzag | sine | triangle
    width_m: float  # peak to peak
    freq_hz: float | None = None  # by time; None: by length
    length_m: float | None = None  # by length: the seam's length of one cycle (the pitch)
    dwell_left: float = 0.0  # [s] by time, [m] of seam by length
    dwell_centre: float = 0.0  # at each pass of the centre line (twice a cycle)
    dwell_right: float = 0.0
    angle_rad: float = 0.0  # the lateral direction turned toward the travel direction
    tilt_rad: float = 0.0  # the weave plane turned about the travel direction
    bias_m: float = 0.0  # the weave's centre, sideways along its direction

    @property
    def by_length(self) -> bool:
        return self.length_m is not None

    @property
    def cycle(self) -> float:
        """One cycle in the pattern's coordinate: [m] by length, [s] by time."""
        return float(self.length_m) if self.by_length else 1.0 / float(self.freq_hz)

    @property
    def text(self) -> str:
        rate = (f"{self.length_m * 1000:g} mm a cycle" if self.by_length
                else f"{self.freq_hz:g} Hz")
        return f"{self.width_m * 1000:g} mm at {rate}"

    def lateral_m(self, u, total) -> np.ndarray:
        """The signed offset [m] along the weave direction at u (s or m, see above) of a
        motion whose coordinate runs 0..total."""
        u = np.asarray(u, float)
        if not total > 0:
            return np.zeros_like(u)
        cycle = self.cycle
        phase = np.mod(u, cycle) / cycle  # 0..1, starting on the centre line going right
        stops = self.shape == "triangle" or self.dwell_centre > 0
        unit = _pattern(phase, self.dwell_left / cycle, self.dwell_centre / cycle,
                        self.dwell_right / cycle, stops)
        if self.shape == "sine":
            unit = np.sin(unit * np.pi / 2)
        span = FADE_CYCLES * cycle if self.by_length else FADE_S
        fade = np.clip(np.minimum(u, total - u) / min(span, total / 4), 0.0, 1.0)
        return (self.bias_m + 0.5 * self.width_m * unit) * fade**2 * (3 - 2 * fade)

    def directions(self, tangents, rotations) -> np.ndarray:
        """(N, 3) unit weave directions. With the travel direction t, the tool's z axis z,
        y = z x t / |z x t| (across the seam: the right-hand side for a torch pointing
        down) and h = t x y (the tool's z without its part along t):
        d = cos(angle) (cos(tilt) y + sin(tilt) h) + sin(angle) t."""
        t = np.asarray(tangents, float)
        t = t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
        y = np.cross(rotations[:, :, 2], t)
        y /= np.maximum(np.linalg.norm(y, axis=1, keepdims=True), 1e-12)
        h = np.cross(t, y)
        across = math.cos(self.tilt_rad) * y + math.sin(self.tilt_rad) * h
        return math.cos(self.angle_rad) * across + math.sin(self.angle_rad) * t

    def offsets(self, times, centre, tangents, rotations) -> np.ndarray:
        """(N, 3) offsets [m] of samples at ``times`` [s] whose programmed (unwoven) TCP is
        at ``centre`` (N, 3) [m] with those travel directions and tool rotations."""
        if self.by_length:
            u = seam_distance(centre)
        else:
            u = np.asarray(times, float) - float(times[0])
        return self.lateral_m(u, float(u[-1]))[:, None] * self.directions(tangents, rotations)


def seam_distance(centre) -> np.ndarray:
    """(N,) distance [m] travelled along the programmed path from its first sample (the
    chords between samples, a few mm apart at most on a weld)."""
    steps = np.linalg.norm(np.diff(np.asarray(centre, float), axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _pattern(phase, left, centre, right, stops: bool) -> np.ndarray:
    """-1..1 of phase 0..1 (0 at phase 0 going right), holding ``right``, ``left`` (shares
    of a cycle) at the edges and, when it ``stops`` on the centre line, ``centre`` at each
    pass of it.

    Each crossing accelerates and decelerates (a trapezoidal lateral speed, :func:`_ramp`):
    a step in the lateral speed would be a step in the joints' speeds.
    """
    if stops:
        c = (1.0 - left - right - 2 * centre) / 4  # four crossings between centre and an edge
        lengths = [c, right, c, centre, c, left, c, centre]
        values = np.array([0, 1, 1, 0, 0, -1, -1, 0, 0], float)
        shift = 0.0
    else:
        c = (1.0 - left - right) / 4  # two crossings from edge to edge, each 2 c long
        lengths = [2 * c, right, 2 * c, left]
        values = np.array([-1, 1, 1, -1, -1], float)
        shift = c  # phase 0 is the middle of the rising crossing: the centre line
    knots = np.concatenate([[0.0], np.cumsum(lengths)])
    knots[-1] = 1.0
    phase = np.mod(np.asarray(phase, float) + shift, 1.0)
    piece = np.clip(np.searchsorted(knots, phase, side="right") - 1, 0, len(knots) - 2)
    width = knots[piece + 1] - knots[piece]
    tau = np.where(width > 0, (phase - knots[piece]) / np.where(width > 0, width, 1.0), 0.0)
    return values[piece] + (values[piece + 1] - values[piece]) * _ramp(tau)


def _ramp(tau, blend=0.25) -> np.ndarray:
    """0..1 over tau 0..1 at a trapezoidal speed: accelerating for ``blend`` of the time,
    cruising, decelerating for ``blend``."""
    peak = 1.0 / (1.0 - blend)
    rising = 0.5 * peak / blend * tau**2
    cruising = peak * (tau - 0.5 * blend)
    falling = 1.0 - 0.5 * peak / blend * (1.0 - tau) ** 2
    return np.where(tau < blend, rising, np.where(tau > 1.0 - blend, falling, cruising))
