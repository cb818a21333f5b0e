"""20 concurrent viewers do not slow the controller's stream, and the monitor stays bounded.

The controller here is this process streaming a 250 Hz trajectory in real
time through an output's own pacing, feeding the monitor from the stream's
callback exactly as ``replay --monitor`` does; the monitor is its own
process, the 20 WebSocket viewers another. Rounds without and with the
viewers alternate, so load from other processes on this shared machine hits
both alike; the medians of the rounds' p95 lateness are compared.
"""

from __future__ import annotations

import statistics

from monitor_fixtures import Viewers, seam_trajectory, stream_monitored

ROUNDS = 5
VIEWERS = 20
# The viewers may cost the stream's p95 lateness at most half a 250 Hz period (2 ms): every
# sample still goes out within its own period. Measured on an idle machine: +0.1 ms; on a
# fresh clone at a load of 2-3 (two cores shared with the 20 viewers): +1.0 ms. A monitor
# that held the stream up would add whole periods.
MAX_GROWTH_MS = 2.0
MAX_MONITOR_GROWTH_KIB = 16 * 1024


def test_twenty_viewers_leave_the_stream_on_time(monitor, er50):
    trajectory = seam_trajectory(er50, speed_m_s=0.8)
    stream_monitored(er50, trajectory, monitor.port)  # warm: the first stream compiles, imports
    rss_before = monitor.rss_kib()
    alone, loaded, received = [], [], []
    for _ in range(ROUNDS):
        alone.append(stream_monitored(er50, trajectory, monitor.port).lateness_p95_ms())
        with Viewers(monitor.url, VIEWERS, trajectory.duration + 10.0) as viewers:
            loaded.append(stream_monitored(er50, trajectory, monitor.port).lateness_p95_ms())
        received.append(min(viewers.received))
    rss_after = monitor.rss_kib()
    growth = statistics.median(loaded) - statistics.median(alone)
    print(f"p95 lateness alone {alone} ms, with {VIEWERS} viewers {loaded} ms; "
          f"monitor {rss_before} -> {rss_after} KiB; fewest states per viewer {received}")
    assert growth <= MAX_GROWTH_MS, (alone, loaded)
    assert rss_after - rss_before <= MAX_MONITOR_GROWTH_KIB, (rss_before, rss_after)
    # Every viewer was served at >= 10 states per second of the stream.
    assert min(received) >= 10 * trajectory.duration, received
