"""Weaving: the TCP oscillates across the seam while it travels along it.

The lateral offset is a function of time with the programmed width (peak to
peak), frequency and dwell at each edge, along the direction perpendicular to
both the travel direction and the tool's z axis. It fades in and out (a
smoothstep over :data:`FADE_S`) so that the motion starts and ends on the seam
at rest.

Shapes (one period = 1 / freq): ``zigzag`` crosses between the edges at a
constant lateral speed (reached and left within a quarter of each crossing:
a step in the lateral speed would be a step in the joints') and dwells at
each edge; ``sine`` follows a sine between the dwells; ``triangle`` crosses
as zigzag does and dwells on the seam's centre line as well as at the edges
(the root of the weld), each dwell ``dwell`` long.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FADE_S = 0.25


@dataclass(frozen=True)
class Weave:
    shape: str  # zigzag | sine | triangle
    width_m: float  # peak to peak
    freq_hz: float
    dwell_s: float = 0.0

    def offset(self, t, duration_s: float) -> np.ndarray:
        """Lateral offset [m] at times t [s] of a motion of ``duration_s``."""
        t = np.asarray(t, float)
        period = 1.0 / self.freq_hz
        phase = np.mod(t, period) / period  # 0..1, starting on the centre line going out
        if self.shape == "triangle":
            unit = _with_dwells(phase, self.dwell_s * self.freq_hz, centre_dwell=True)
        else:
            unit = _with_dwells(phase, self.dwell_s * self.freq_hz, centre_dwell=False)
            if self.shape == "sine":
                unit = np.sin(unit * np.pi / 2)
        fade = np.clip(np.minimum(t, duration_s - t) / min(FADE_S, duration_s / 4), 0.0, 1.0)
        return 0.5 * self.width_m * unit * fade**2 * (3 - 2 * fade)

    def lateral(self, tangents, rotations) -> np.ndarray:
        """(N, 3) unit directions across the seam: tool z x travel direction."""
        side = np.cross(rotations[:, :, 2], tangents)
        norm = np.linalg.norm(side, axis=1, keepdims=True)
        return side / np.maximum(norm, 1e-12)


def _with_dwells(phase, dwell_share, centre_dwell: bool) -> np.ndarray:
    """-1..1 of phase 0..1 (0 at phase 0 going out, +1 from 1/4, -1 from 3/4), held for
    ``dwell_share`` of a period at each edge (and, for the triangle, on the centre line).

    Each crossing accelerates and decelerates (a trapezoidal lateral speed, :func:`_ramp`):
    a step in the lateral speed would be a step in the joints' speeds.
    """
    d = dwell_share
    if centre_dwell:
        r = (1.0 - 4 * d) / 4  # four crossings between the centre and an edge
        knots = np.array([0, r, r + d, 2 * r + d, 2 * r + 2 * d, 3 * r + 2 * d,
                          3 * r + 3 * d, 4 * r + 3 * d, 1.0])
        values = np.array([0, 1, 1, 0, 0, -1, -1, 0, 0], float)
        shift = 0.0
    else:
        r = (1.0 - 2 * d) / 4  # two crossings from edge to edge, each 2 r long
        knots = np.array([0, 2 * r, 2 * r + d, 4 * r + d, 1.0])
        values = np.array([-1, 1, 1, -1, -1], float)
        shift = r  # phase 0 is the middle of the rising crossing: the centre line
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
