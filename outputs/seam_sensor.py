"""A laser-line seam sensor's model: where it looks, what one profile says, noise and latency.

The sensor is mounted on the tool and projects a line across the seam a fixed
``lookahead`` ahead of the TCP along the travel direction. Its frame, from the
TCP's pose and the travel direction ``d`` (world):

- ``z``: the tool's z axis (the torch points along it, into the groove);
- ``x``: ``d`` made square to ``z`` (the travel);
- ``lateral = x × z``: the seam's left (:mod:`outputs.seams` takes lateral =
  opening direction × tangent, and the groove opens against the torch's z).

The nominal line point is ``c = tcp + lookahead x``; the profile is ``rays``
rays parallel to ``z``, spread over ``fan`` along ``lateral``, starting
``standoff`` before ``c`` and ``range`` long (the ray casts are PyBullet's,
:mod:`outputs.pybullet.laser_line`; this module is numpy only). Each hit's
range gets Gaussian noise (``noise``, seeded). The root is where the two
flanks' fitted lines cross (:func:`root_of_profile`); the reading gives its
offset from ``c``: ``lateral`` along the sensor's lateral axis and ``height``
along ``-z`` (positive: the root is nearer the sensor than nominal), and the
root's world position. A reading is available ``latency`` after it was taken
(:class:`DelayLine`), tagged with the time and the pose it was taken at.

Operator units in the cell file's ``sensors`` section (:func:`parse_sensor`).
"""

from __future__ import annotations

import collections
import enum
import math
from dataclasses import dataclass

import numpy as np

from units import m_to_mm, mm_to_m, ms_to_s, s_to_ms

# A point farther than this from a flank's line is not on the flank [m], at least (and
# three noise sigmas with noise): the plates' tops are millimetres off it.
MIN_TOLERANCE_M = 2e-4
SPLIT_PASSES = 3
_DEFAULTS_MM = {"lookahead_mm": 30.0, "standoff_mm": 40.0, "range_mm": 80.0,
                "fan_mm": 20.0, "noise_mm": 0.0, "latency_ms": 0.0, "min_depth_mm": 1.0}
# The cell file's bounds, (low, high, low allowed): a laser-line sensor's of the trade,
# beyond them a typing error (a latency of 1e9 ms would never give a reading).
_BOUNDS = {"lookahead_mm": (0.0, 200.0, False), "standoff_mm": (0.0, 500.0, False),
           "range_mm": (0.0, 1000.0, False), "fan_mm": (0.0, 200.0, False),
           "noise_mm": (0.0, 5.0, True), "latency_ms": (0.0, 500.0, True),
           "min_depth_mm": (0.0, 50.0, False)}
RAYS_RANGE = (7, 512)
MAX_SEED = 2**32 - 1


class ReadingStatus(enum.Enum):
    FOUND = "found"
    LOST = "lost"


@dataclass(frozen=True)
class SensorConfig:
    """A laser-line sensor, SI: lengths [m], times [s]."""

    name: str = "laser"
    lookahead: float = 0.030  # ahead of the TCP along the travel
    standoff: float = 0.040  # ray origins before the nominal line point (clear of the wrist)
    range: float = 0.080  # ray length
    fan: float = 0.020  # the line's width across the seam
    rays: int = 41
    noise: float = 0.0  # Gaussian sigma of each ray's range
    latency: float = 0.0  # from the reading's time to its use
    min_depth: float = 0.001  # a profile shallower than this has no seam
    seed: int = 0

    def text(self) -> str:
        return (f"sensor {self.name}: look-ahead {m_to_mm(self.lookahead):g} mm, {self.rays} "
                f"rays over {m_to_mm(self.fan):g} mm, noise {m_to_mm(self.noise):g} mm, "
                f"latency {s_to_ms(self.latency):g} ms")


@dataclass(frozen=True)
class SeamReading:
    status: ReadingStatus
    message: str
    time_s: float  # when it was taken (the output's time base)
    lateral_m: float  # the root's offset from the nominal line point, across [m]
    height_m: float  # ... along -z (towards the sensor) [m]
    root: np.ndarray | None  # the root, world [m] (None when LOST)
    line_point: np.ndarray  # the nominal line point c, world [m]
    hits: int  # rays that hit something
    # the profile in the sensor's frame, per ray (rays, 2) [m]: its lateral position and its
    # hit's distance along it beyond the nominal line point (range - standoff, noise added;
    # NaN: no hit); None without rays
    profile_m: np.ndarray | None = None
    frame: SensorFrame | None = None  # where it looked (its lateral and ray axes)

    @property
    def found(self) -> bool:
        return self.status is ReadingStatus.FOUND


@dataclass(frozen=True)
class SensorFrame:
    """Where the sensor looks, world: the nominal line point and its axes."""

    line_point: np.ndarray
    travel: np.ndarray  # x
    lateral: np.ndarray  # y, across the seam
    axis: np.ndarray  # z, the rays' direction

    def ray_ends(self, config: SensorConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Ray starts and ends (rays, 3) and each ray's lateral position (rays,) [m]."""
        across = np.linspace(-config.fan / 2, config.fan / 2, config.rays)
        base = self.line_point + np.outer(across, self.lateral)
        starts = base - config.standoff * self.axis
        return starts, starts + config.range * self.axis, across


def sensor_frame(tcp_pose, travel, config: SensorConfig) -> SensorFrame | None:
    """The sensor's frame for the TCP at ``tcp_pose`` (4, 4) moving along ``travel`` (3,);
    None when the travel is along the tool's axis (no "ahead" to look at)."""
    axis = np.asarray(tcp_pose, dtype=float)[:3, 2]
    forward = np.asarray(travel, dtype=float) - (np.asarray(travel) @ axis) * axis
    norm = float(np.linalg.norm(forward))
    if norm < 1e-6:
        return None
    forward /= norm
    point = np.asarray(tcp_pose)[:3, 3] + config.lookahead * forward
    return SensorFrame(point, forward, np.cross(forward, axis), axis)


def root_of_profile(across, depth, min_depth: float,
                    tolerance: float = MIN_TOLERANCE_M) -> tuple[float, float] | None:
    """The groove's root (lateral, depth) [m] from a profile's points, or None.

    ``across`` [m] increasing, ``depth`` [m] along the rays (NaN: no hit, skipped). The
    deepest point splits the profile (left out: it may be on either flank); each flank is
    grown outwards from its three points next to the split while the next point lies
    within ``tolerance`` [m] of the line fitted so far (the plates' tops beside a
    V-groove, at any tilt, break it off); the root is where the two lines cross: finer
    than the rays' spacing, the noise averaged.
    The point before a break is dropped too (a ray just past the plate's edge is off the
    flank's line by less than the tolerance and would bias it). With noise the deepest
    point may be a ray or two off the root, on the other flank: the split is then made
    again at the root found, either side of it, until it stays (at most
    :data:`SPLIT_PASSES` times)."""
    across, depth = np.asarray(across, dtype=float), np.asarray(depth, dtype=float)
    hit = ~np.isnan(depth)
    if hit.sum() < 5 or np.nanmax(depth) - np.nanmin(depth) < min_depth:
        return None
    ys, zs = across.tolist(), depth.tolist()  # floats: a few dozen points, summed by hand
    deepest = int(np.nanargmax(depth))  # on either flank: left out at first
    split = (deepest - 1, deepest + 1)  # the left flank's last point, the right's first
    root = None
    for _ in range(SPLIT_PASSES):
        root = _crossing(ys, zs, hit, *split, tolerance)
        if root is None:
            return None
        right = int(np.searchsorted(across, root[0]))  # the first point right of the root
        if (right - 1, right) == split:
            break
        split = (right - 1, right)
    y, z = root
    if not across[0] <= y <= across[-1]:
        return None
    return y, z


def _crossing(ys, zs, hit, left_end: int, right_start: int,
              tolerance: float) -> tuple[float, float] | None:
    """Where the flanks grown left from ``left_end`` and right from ``right_start`` cross."""
    lines = []
    for side in (range(left_end, -1, -1), range(right_start, len(ys))):
        fit, last = _LineFit(), None
        for i in side:
            if not hit[i]:
                continue  # a missing point (a ray along a mesh edge, a shadow): skipped
            if fit.count >= 3 and abs(fit.at(ys[i]) - zs[i]) > tolerance:
                fit.remove(ys[last], zs[last])  # it may straddle the kink: near, not on
                break
            fit.add(ys[i], zs[i])
            last = i
        if fit.count < 2:
            return None
        lines.append(fit.line())
    (a1, b1), (a2, b2) = lines
    if abs(a1 - a2) < 1e-6:  # parallel flanks: no V
        return None
    y = (b2 - b1) / (a1 - a2)
    return float(y), float(a1 * y + b1)


class _LineFit:
    """Least squares z = a y + b over points added and removed one at a time."""

    def __init__(self):
        self.count, self.sy, self.sz, self.syy, self.syz = 0, 0.0, 0.0, 0.0, 0.0

    def add(self, y: float, z: float, sign: int = 1) -> None:
        self.count += sign
        self.sy += sign * y
        self.sz += sign * z
        self.syy += sign * y * y
        self.syz += sign * y * z

    def remove(self, y: float, z: float) -> None:
        self.add(y, z, -1)

    def line(self) -> tuple[float, float]:
        n = self.count
        slope = (n * self.syz - self.sy * self.sz) / (n * self.syy - self.sy ** 2)
        return slope, (self.sz - slope * self.sy) / n

    def at(self, y: float) -> float:
        slope, offset = self.line()
        return slope * y + offset


def no_frame_reading(config: SensorConfig, tcp_pose, time_s: float) -> SeamReading:
    """LOST: the torch moves along its own axis, the sensor has no line ahead of it."""
    return SeamReading(ReadingStatus.LOST, f"The {config.name} sensor has no line ahead at "
                       f"t = {time_s:.3f} s: the torch moves along its own axis.", time_s,
                       math.nan, math.nan, None, np.asarray(tcp_pose)[:3, 3].copy(), 0)


def reading_from_ranges(config: SensorConfig, frame: SensorFrame, time_s: float, ranges,
                        rng: np.random.Generator | None = None) -> SeamReading:
    """A reading from each ray's hit distance along it [m] (NaN: no hit), noise added."""
    ranges = np.asarray(ranges, dtype=float)
    if config.noise > 0 and rng is not None:
        ranges = ranges + rng.normal(0.0, config.noise, ranges.shape)
    _, _, across = frame.ray_ends(config)
    depth = ranges - config.standoff  # along the rays, from the nominal line point
    hits = int((~np.isnan(ranges)).sum())
    profile = np.column_stack([across, depth])
    root = root_of_profile(across, depth, config.min_depth,
                           max(MIN_TOLERANCE_M, 3 * config.noise))
    if root is None:
        why = "no groove in the profile" if hits >= 5 else f"{hits} of {config.rays} rays hit"
        return SeamReading(ReadingStatus.LOST, f"The {config.name} sensor lost the seam at "
                           f"t = {time_s:.3f} s ({why}).", time_s, math.nan, math.nan, None,
                           frame.line_point, hits, profile, frame)
    lateral, below = root
    world = frame.line_point + lateral * frame.lateral + below * frame.axis
    return SeamReading(ReadingStatus.FOUND, f"The {config.name} sensor found the seam "
                       f"{m_to_mm(lateral):+.2f} mm across and {m_to_mm(-below):+.2f} mm up "
                       f"from its line at t = {time_s:.3f} s.", time_s, lateral, -below,
                       world, frame.line_point, hits, profile, frame)


class DelayLine:
    """Items (readings) become available ``latency`` [s] after their time, in order."""

    def __init__(self, latency: float):
        self.latency = float(latency)
        self._queue: collections.deque[tuple[float, object]] = collections.deque()

    def push(self, time_s: float, item) -> None:
        self._queue.append((float(time_s), item))

    def ready(self, now_s: float) -> list:
        """The items of time at or before ``now_s - latency`` not given out yet."""
        out = []
        while self._queue and self._queue[0][0] + self.latency <= now_s + 1e-12:
            out.append(self._queue.popleft()[1])
        return out


def parse_sensor(name: str, raw, error) -> SensorConfig:
    """A sensor of the cell file's ``sensors`` section (mm, ms); ``error(key, problem)``
    makes the file's error. Keys: those of _DEFAULTS_MM, ``rays`` and ``seed``."""
    if not isinstance(raw, dict):
        raise error(name, "must be a mapping")
    allowed = {*_DEFAULTS_MM, "rays", "seed"}
    unknown = sorted(set(raw) - allowed, key=str)
    if unknown:
        raise error(f"{name}.{str(unknown[0])[:40]}",
                    f"is unknown; allowed: {', '.join(sorted(allowed))}")
    values = {}
    for key, default in _DEFAULTS_MM.items():
        value = raw.get(key, default)
        low, high, closed = _BOUNDS[key]
        allowed = f"{low:g} {'<=' if closed else '<'} {key} <= {high:g}"
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or not (low <= value if closed else low < value) \
                or value > high:
            raise error(f"{name}.{key}", f"must be a number, {allowed} (got {value!r:.40})")
        values[key] = float(value)
    if values["standoff_mm"] >= values["range_mm"]:
        raise error(f"{name}.range_mm", f"must be longer than standoff_mm "
                    f"({values['standoff_mm']:g}): the rays start that far before the line")
    rays, seed = raw.get("rays", 41), raw.get("seed", 0)
    if isinstance(rays, bool) or not isinstance(rays, int) \
            or not RAYS_RANGE[0] <= rays <= RAYS_RANGE[1]:
        raise error(f"{name}.rays",
                    f"must be an integer, {RAYS_RANGE[0]} <= rays <= {RAYS_RANGE[1]}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise error(f"{name}.seed", f"must be an integer, 0 <= seed <= {MAX_SEED}")
    metres = {k: float(mm_to_m(values[k])) for k in values if k.endswith("_mm")}
    return SensorConfig(name, metres["lookahead_mm"], metres["standoff_mm"], metres["range_mm"],
                        metres["fan_mm"], rays, metres["noise_mm"],
                        float(ms_to_s(values["latency_ms"])), metres["min_depth_mm"], seed)
