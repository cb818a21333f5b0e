"""The laser-line seam sensor in PyBullet: one ``rayTestBatch`` per reading.

The rays (:class:`outputs.seam_sensor.SensorFrame`) hit whatever the
simulation holds: the scene's seams and obstacles. A ray whose first hit is
the robot itself (its torch in the way) counts as no hit, as a shadowed
camera pixel does. The noise's generator is seeded from the sensor's config,
so a run is repeatable.
"""

from __future__ import annotations

import numpy as np

from outputs.pybullet.bullet import errors_as_output_error, pybullet
from outputs.seam_sensor import (
    SeamReading,
    SensorConfig,
    no_frame_reading,
    reading_from_ranges,
    sensor_frame,
)


class LaserLine:
    """A sensor casting its rays in the PyBullet ``client``; ``robot_body`` is not seen."""

    def __init__(self, client: int, config: SensorConfig, robot_body: int | None = None):
        self.client, self.config, self.robot_body = client, config, robot_body
        self.rng = np.random.default_rng(config.seed)

    def measure(self, time_s: float, tcp_pose, travel) -> SeamReading:
        """A reading with the TCP at ``tcp_pose`` (4, 4), moving along ``travel`` (3,)."""
        frame = sensor_frame(tcp_pose, travel, self.config)
        if frame is None:
            return no_frame_reading(self.config, tcp_pose, time_s)
        starts, ends, _ = frame.ray_ends(self.config)
        with errors_as_output_error(f"the {self.config.name} sensor"):
            hits = pybullet.rayTestBatch(starts.tolist(), ends.tolist(),
                                         physicsClientId=self.client)
        ranges = np.array([h[2] * self.config.range
                           if h[0] >= 0 and h[0] != self.robot_body else np.nan
                           for h in hits])
        return reading_from_ranges(self.config, frame, time_s, ranges, self.rng)
