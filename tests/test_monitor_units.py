"""The monitor's parts without a browser: the channel never blocks, the hub stays bounded,
the state source bounds what it sends, the stream's lateness is measured as the pacing does."""

from __future__ import annotations

import asyncio
import json
import socket
import time
import urllib.request
from types import SimpleNamespace

import numpy as np
import pytest
from monitor_fixtures import start_monitor

import main
from monitor.channel import Publisher, monitor_listening
from monitor.cli_source import MotionSource
from monitor.hub import MAX_VIEWERS, Hub
from monitor.snapshot import MAX_PATH_POINTS, StateSource, bounded_points_mm, path_row


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


@pytest.fixture
def receiver(tmp_path):
    path = tmp_path / "m.sock"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(str(path))
    sock.setblocking(False)
    yield path, sock
    sock.close()


def drain(sock) -> list[dict]:
    out = []
    while True:
        try:
            out.append(json.loads(sock.recv(1 << 20)))
        except BlockingIOError:
            return out


def test_no_monitor_is_a_dropped_state_not_an_error(tmp_path):
    publisher = Publisher(tmp_path / "nobody.sock")
    assert not monitor_listening(tmp_path / "nobody.sock")
    assert publisher.publish({"a": 1}) is False
    assert publisher.dropped == 1


def test_a_monitor_that_does_not_read_never_blocks_the_controller(receiver):
    path, sock = receiver
    publisher = Publisher(path)
    assert monitor_listening(path)
    started = time.perf_counter()
    results = [publisher.publish({"k": k, "pad": "x" * 4000}, force=True) for k in range(2000)]
    elapsed = time.perf_counter() - started
    assert not all(results) and publisher.dropped > 0  # the queue filled: states dropped
    assert elapsed < 1.0  # 2000 sends, never waiting for the reader
    assert drain(sock)[0]["k"] == 0


def test_the_publisher_keeps_to_its_rate_unless_forced(receiver):
    path, sock = receiver
    clock = Clock()
    publisher = Publisher(path, rate_hz=30.0, clock=clock)
    sent = []
    for _ in range(300):  # one second at 300 calls per second, the monitor reading
        sent.append(publisher.publish({"t": clock.now}))
        clock.now += 1 / 300
        drain(sock)
    assert 29 <= sum(sent) <= 31 and publisher.dropped == 0
    assert publisher.publish({"last": True}, force=True)
    assert drain(sock)[-1] == {"last": True}


def test_the_hub_merges_states_and_a_new_session_starts_afresh():
    hub = Hub()
    hub.take(json.dumps({"session": "a", "joints_deg": [1], "path_mm": [[0, 0, 0]]}).encode())
    hub.take(json.dumps({"session": "a", "joints_deg": [2]}).encode())
    assert hub.latest == {"session": "a", "joints_deg": [2], "path_mm": [[0, 0, 0]]}
    hub.take(json.dumps({"session": "b", "joints_deg": [3]}).encode())
    assert hub.latest == {"session": "b", "joints_deg": [3]}
    hub.take(b"not json")
    hub.take(b"[1, 2]")
    assert hub.invalid == 2 and hub.latest["session"] == "b"


def test_a_slow_viewer_holds_one_state_and_gets_the_newest():
    async def scenario():
        hub = Hub()
        hub.take(b'{"session": "s", "k": 0}')
        viewer = hub.join()
        assert json.loads(await viewer.next()) == {"session": "s", "k": 0}  # the full state
        for k in range(1, 10_000):
            hub.take(json.dumps({"session": "s", "k": k}).encode())
        assert json.loads(await viewer.next())["k"] == 9_999
        assert viewer.skipped == 9_998
        others = [hub.join() for _ in range(MAX_VIEWERS)]
        assert others[-1] is None and len(hub.viewers) == MAX_VIEWERS
        hub.leave(viewer)
        assert hub.join() is not None
    asyncio.run(scenario())


def test_points_are_bounded_and_keep_both_ends():
    points = np.column_stack([np.linspace(0, 1, 10_000)] * 3)
    bounded = bounded_points_mm(points, MAX_PATH_POINTS)
    assert len(bounded) == MAX_PATH_POINTS
    assert bounded[0] == [0.0, 0.0, 0.0] and bounded[-1] == [1000.0, 1000.0, 1000.0]
    assert bounded_points_mm(None, 10) is None and bounded_points_mm([], 10) is None


def test_the_path_goes_with_a_change_and_once_a_second(receiver, er50):
    path, sock = receiver
    clock = Clock()
    source = StateSource(Publisher(path, rate_hz=30.0, clock=clock), "test", clock=clock)
    line = np.array([[1.0, 0.0, 0.5], [1.0, 0.2, 0.5]])
    messages = []
    for k in range(60):  # two seconds at 30 Hz, the path unchanged, one message said
        if k == 10:
            source.say("warning", "something to say")
        source.publish(source.kinematics(er50, er50.home), geometry_key=1, path_m=line)
        clock.now += 1 / 30
        messages += drain(sock)
    source.publish({}, geometry_key=2, path_m=line[:1], force=True)
    messages += drain(sock)
    assert len(messages) >= 58
    with_path = [m for m in messages if "path_mm" in m]
    assert 2 <= len(with_path) <= 4  # the first, then once a second, then the change
    assert with_path[-1]["path_mm"] == [[1000.0, 0.0, 500.0]]
    with_messages = [m for m in messages if "messages" in m]
    assert len(with_messages) == len(with_path) + 1  # with the path, and when one was said
    assert with_messages[1]["messages"][-1]["text"] == "something to say"
    assert messages[5]["tcp_mm"] == pytest.approx(
        (er50.fk(er50.home)[:3, 3] * 1000).tolist(), abs=1e-3)


def test_stream_lateness_is_measured_against_the_deadlines(tmp_path, er50):
    clock = Clock()
    trajectory = SimpleNamespace(times=np.arange(100) / 250.0, rate_hz=250.0,
                                 q=np.tile(er50.home, (100, 1)))
    watch = MotionSource(Publisher(tmp_path / "none.sock", clock=clock), er50, trajectory,
                         "test", "none", clock=clock)
    late_first = 0.003  # the first sample itself came 3 ms late: the anchor moves back
    for k, t in enumerate(trajectory.times):
        clock.now = 100.0 + t + (late_first if k == 0 else 0.0)
        clock.now += 0.002 if k in (50, 51, 52, 53, 54) else 0.0  # five samples 2 ms late
        clock.now += 0.010 if k >= 80 else 0.0  # a stall at 80: re-anchored, counted once
        watch.on_sample(k, float(t), trajectory.q[k])
    lateness_ms = watch._lateness_s * 1000
    assert np.count_nonzero(lateness_ms > 1.0) == 6  # 50..54 and the stall at 80
    assert lateness_ms[80] == pytest.approx(10.0)
    assert watch.lateness_p95_ms() == pytest.approx(2.0, abs=0.01)


def test_step_with_monitor_publishes_its_robot_program_and_outcome(er50, capsys):
    monitor = start_monitor()
    try:
        code = main.main(["step", "--robot", "leg", "--length", "100", "--height", "40",
                          "--duration", "1", "--output", "none", "--monitor",
                          str(monitor.port)])
        assert code == 0, capsys.readouterr().err
        with urllib.request.urlopen(monitor.url + "state.json", timeout=5) as response:
            state = json.loads(response.read())
    finally:
        monitor.stop()
    assert state["robot_name"] == "leg" and state["source"] == "cli"
    assert state["program"]["name"] == "step: 1 x 100 mm"
    assert state["activity"] == "idle" and len(state["joints_deg"]) == 3
    assert [m["level"] for m in state["messages"]] == ["info", "info"]
    assert "not executed" in state["messages"][-1]["text"]


def test_the_window_source_adds_what_the_page_needs_to_the_window_state(receiver):
    from gui_testing import started

    from er50_gui.controllers.motion_runner import MotionOutcome, MotionStatus
    from monitor.window_source import WindowSource

    path, sock = receiver
    state = started()
    try:
        source = WindowSource(state, Publisher(path), clock=state.clock)  # the log's clock
        assert source.publish()
        message = drain(sock)[-1]
        assert set(state.state_dict()) <= set(message)  # the state file's keys, all of them
        assert message["activity"] == "idle" and message["source"] == "window"
        assert len(message["limits_deg"]) == 6 and len(message["links_mm"]) >= 7
        assert message["messages"][-1]["text"] == state.log.entries[-1].text
        assert abs(message["messages"][-1]["time"] - time.time()) < 60.0
        for status, shown in ((MotionStatus.STOPPED, "stopped"),
                              (MotionStatus.REJECTED, "error"),
                              (MotionStatus.COMPLETED, "idle")):
            source._motion_finished(MotionOutcome("MoveJ", status, "", 0, None))
            assert source.publish(force=True)
            assert drain(sock)[-1]["activity"] == shown
    finally:
        state.close()


@pytest.mark.parametrize(("tcp", "row"), [
    ((0.0, 0.0, 0.0), 1), ((0.5, 0.01, 0.0), 1), ((1.0, 0.0, 0.0), 2), ((1.0, 0.4, 0.0), 2),
    ((1.0, 1.0, 0.0), 2), ((-0.3, 0.0, 0.0), 1), ((1.2, 0.6, 0.0), 2),
])
def test_the_path_row_is_the_segment_nearest_the_tcp(tcp, row):
    corner = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]  # rows 1, 2, 3
    assert path_row(corner, tcp) == row
    assert path_row(None, tcp) is None and path_row([[0.0, 0.0, 0.0]], tcp) == 1


def test_a_long_trace_is_picked_from_before_it_is_converted():
    # it runs in the stream's thread: of a 20,000-point trace only the 400 points picked are
    # converted (counted by the points themselves), never the whole trace per state
    from collections import deque

    converted = []

    class Point:
        def __init__(self, x):
            self.x = x

        def __array__(self, dtype=None, copy=None):
            converted.append(self.x)
            return np.array([self.x, 0.0, 0.0], dtype=dtype)

    trace = deque((Point(k * 1e-3) for k in range(20_000)), maxlen=20_000)
    bounded = bounded_points_mm(trace, 400)
    assert len(bounded) == 400 and bounded[-1] == [19999.0, 0.0, 0.0]
    assert len(converted) == 400


def test_the_touches_shown_are_the_searches_events_in_mm():
    """A run's search events (their found points, world [m], and offsets [mm]) as the page
    gets them: world mm to 0.001 mm, in the order found; other events are not touches."""
    from monitor.snapshot import touch_rows
    from programs.execution import RecordedEvent

    events = [RecordedEvent(0.5, 6, "search", "sz", -2.0000004, found_m=(1.5, -0.2, 0.3120004)),
              RecordedEvent(0.7, 8, "set", "gas", 1),
              RecordedEvent(1.2, 9, "search", "sx", 3.1234567, found_m=(1.3994, -0.28, 0.305))]
    assert touch_rows(events) == [
        {"name": "sz", "found_mm": [1500.0, -200.0, 312.0], "offset_mm": -2.0},
        {"name": "sx", "found_mm": [1399.4, -280.0, 305.0], "offset_mm": 3.123}]
