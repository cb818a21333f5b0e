"""Weaving: the TCP oscillates across the seam while it travels along it.

The lateral offset is a function of time with the programmed width (peak to
peak), frequency and dwell at each edge, along the direction perpendicular to
both the travel direction and the tool's z axis. It fades in and out (a
smoothstep over :data:`FADE_S`) so that the motion starts and ends on the seam
at rest.

Shapes (one period = 1 / freq): ``zigzag`` crosses between the edges at a
constant lateral speed and dwells at each edge; ``sine`` follows a sine
between the dwells; ``triangle`` crosses at a constant speed as zigzag does
and dwells on the seam's centre line as well as at the edges (the root of
the weld), each dwell ``dwell`` long.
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
    """-1..1 triangle wave of phase 0..1 (0 at phase 0, +1 at 1/4, -1 at 3/4), held for
    ``dwell_share`` of a period at each edge (and at the centre crossings)."""
    # Key points of one period: (phase, value); dwells stretch the edges.
    d = dwell_share
    if centre_dwell:
        ramp = (1.0 - 4 * d) / 4  # four ramps, two edge and two centre dwells
        knots = [0, ramp, ramp + d, 2 * ramp + d, 2 * ramp + 2 * d, 3 * ramp + 2 * d,
                 3 * ramp + 3 * d, 4 * ramp + 3 * d, 1.0]
        values = [0, 1, 1, 0, 0, -1, -1, 0, 0]
    else:
        ramp = (1.0 - 2 * d) / 4
        knots = [0, ramp, ramp + d, 3 * ramp + d, 3 * ramp + 2 * d, 1.0]
        values = [0, 1, 1, -1, -1, 0]
    return np.interp(phase, knots, values)
