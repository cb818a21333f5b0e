"""The IK server on a real ROS 2 graph: ``main.py ros2-ik-server`` and a client process.

The server is the real command (the solver in its process, rclpy in its ROS 2
child); the client is another process of the ROS 2 venv sending JSON requests
on /NAME/ik_request and reading /NAME/ik_response.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import numpy as np
import pytest
from ros2_fixtures import start_ik_client

from outputs.ros2.ik_server import request_text

pytestmark = pytest.mark.ros2
NAME = "test_ik"


@pytest.fixture
def ik_server(ros2_domain):
    server = subprocess.Popen([sys.executable, "main.py", "ros2-ik-server", "--robot", "er50",
                               "--name", NAME], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    line = server.stdout.readline()
    assert "ready" in line, server.stderr.read()
    yield server
    server.send_signal(signal.SIGINT)
    try:
        server.wait(timeout=10)
    finally:
        if server.poll() is None:
            server.kill()
        server.stdout.close()
        server.stderr.close()


def test_the_server_answers_the_nearest_in_limit_solution_and_its_status(er50, ik_server,
                                                                        tmp_path):
    rng = np.random.default_rng(13)
    lower, upper = er50.limits[:, 0], er50.limits[:, 1]
    margin = 0.1 * (upper - lower)
    joints = rng.uniform(lower + margin, upper - margin, size=(12, er50.n))
    requests = [request_text(k, er50.fk(q), seed=q + 0.01) for k, q in enumerate(joints)]
    requests += [
        json.dumps({"id": "far", "position_m": [10.0, 0.0, 1.0],
                    "orientation_xyzw": [0, 0, 0, 1]}),
        json.dumps({"id": "no-position", "orientation_xyzw": [0, 0, 0, 1]}),
        json.dumps({"position_m": [1, 0, 1], "pad": "x" * 5000}),  # refused unread: no id
        "not json",
    ]
    client = start_ik_client(tmp_path, NAME, requests)
    try:
        answers = client.wait_for(len(requests), timeout_s=60)
    finally:
        client.stop()
    assert len(answers) == len(requests)
    for k, q in enumerate(joints):
        response = answers[k]["response"]
        assert response["id"] == k
        assert response["status"] in ("ok", "near_singular"), response["message"]
        found = np.array(response["joints_rad"])
        np.testing.assert_allclose(found, q, rtol=0, atol=1e-6)  # the one nearest the seed
        np.testing.assert_allclose(er50.fk(found), er50.fk(q), rtol=0, atol=1e-9)
        assert response["joint_names"] == list(er50.joint_names)
    far, missing, big, garbage = (a["response"] for a in answers[len(joints):])
    assert far["id"] == "far" and far["status"] == "unreachable" and far["joints_rad"] is None
    assert missing["status"] == "bad_request"
    assert "position_m must be a list of 3 numbers" in missing["message"]
    assert big["status"] == "bad_request" and "at most 4096" in big["message"]
    assert garbage["status"] == "bad_request" and "not JSON" in garbage["message"]
