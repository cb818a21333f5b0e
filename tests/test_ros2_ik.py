"""The IK server: its answers (ids as ``serve`` takes them, malformed requests, the bounded
queue) and the real command on a ROS 2 graph with a client process.

The server on the graph is the real command (the solver in its process, rclpy in its
ROS 2 child); the client is another process of the ROS 2 venv sending JSON requests on
/NAME/ik_request and reading /NAME/ik_response (tests/ros2_peers.py, ``ik``). The queue
is also driven without ROS: a stand-in node (the ROS 2 Python named by ER50_ROS2_PYTHON)
writes a burst of request frames at once.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ElementTree
from collections import Counter

import numpy as np
import pytest
from ros2_fixtures import start_ik_client

from cli.serve_commands import Server
from outputs.ros2.environment import LOOPBACK_PROFILE, PROJECT_DIR, node_environment
from outputs.ros2.ik_server import MAX_QUEUED, IkServer, answer, request_text

NAME = "test_ik"
# The client's publisher keeps the last 1000 (reliable): a longer burst than its history can
# lose requests at the client itself when the server's node lags (seen at a load of 3: 819
# of 2000), which no server can answer. Within it, none may be lost on the server's side.
BURST = 1000
KEYS = ("FASTDDS_DEFAULT_PROFILES_FILE", "ROS_AUTOMATIC_DISCOVERY_RANGE")


@pytest.fixture(scope="module")
def target(er50) -> dict:
    """The request's fields for the robot's home pose (reachable, within the ranges)."""
    request = json.loads(request_text(None, er50.fk(er50.home)))
    del request["id"]
    return request


# ------------------------------------------------------------------ answers, without ROS
@pytest.mark.parametrize("request_id", [7, -3, 2.5, "weld-1", "", None])
def test_a_valid_id_is_echoed(er50, request_id, target):
    response = answer(er50, json.dumps({"id": request_id, **target}).encode())
    assert response["id"] == request_id and type(response["id"]) is type(request_id)
    assert response["status"] != "bad_request", response["message"]


@pytest.mark.parametrize("request_id", [True, False, [1], {"k": 1}])
def test_an_id_serve_refuses_is_refused_with_serves_sentence(er50, request_id, target):
    text = json.dumps({"id": request_id, **target}).encode()
    response = answer(er50, text)
    served = Server(er50).answer(json.dumps({"id": request_id, "op": "fk",
                                             "joints_deg": [0] * 6}).encode())
    assert response["status"] == "bad_request" and response["id"] is None
    assert response["message"] == served["error"]
    assert response["message"].startswith("id must be null, a string or a finite number, got ")


@pytest.mark.parametrize("text", [b'{"id": NaN, "position_m": [1, 0, 1]}',
                                  b'{"id": 1, "position_m": [Infinity, 0, 1]}'])
def test_json_constants_are_not_json(er50, text):
    response = answer(er50, text)
    assert response["status"] == "bad_request" and response["id"] is None
    assert response["message"].startswith("not JSON (")


@pytest.mark.parametrize("depth", [1500, 2000])
def test_deep_nesting_is_a_bad_request_not_a_crash(er50, depth):
    for text in (b"[" * depth, b'{"id": 5, "position_m": ' + b"[" * depth + b"]" * depth + b"}"):
        response = answer(er50, text)
        assert response["status"] == "bad_request" and response["id"] is None
        assert response["message"].startswith("not JSON (nested too deep)"), response
        json.dumps(response)  # one line of JSON


def test_a_request_over_4096_bytes_is_refused_and_a_field_named_oversize_is_not(er50):
    assert "at most 4096" in answer(er50, b"[" * 4097)["message"]
    response = answer(er50, json.dumps({"oversize": 5}).encode())
    assert "position_m must be a list of 3 numbers" in response["message"]


STAND_IN_NODE = """\
import json, os, signal, sys, threading
sys.path.insert(0, {project!r})
from outputs.ros2 import protocol as p

count = {count}
out = sys.stdout.fileno()
p.write_all(out, p.frame(p.READY, b""))
texts = [json.dumps({{"id": k, **{target!r}}}).encode() for k in range(count)]
burst = b"".join(p.frame(p.IK_REQUEST, p.doubles(0.0) + t) for t in texts)
# all at once, as DDS hands a burst over, while the answers are read
threading.Thread(target=p.write_all, args=(out, burst), daemon=True).start()
reader, answers, stop_after = p.FrameReader(), [], {stop_after}
while len(answers) < count:
    data = os.read(0, 1 << 16)
    if not data:
        break
    before = len(answers)
    answers += [json.loads(pay) for kind, pay in reader.feed(data) if kind == p.IK_ANSWER]
    if stop_after is not None and before < stop_after <= len(answers):
        os.kill(os.getppid(), signal.SIGTERM)  # serving (it answered): stop it as Ctrl-C does
with open({answers_path!r}, "w") as file:
    json.dump(answers, file)
os.read(0, 1)  # until the server closes its input
"""


def serve_a_stand_in_burst(model, target, tmp_path, monkeypatch, max_requests: int | None,
                           count: int = BURST, stop_after: int | None = None):
    """The server's answers to ``count`` request frames written at once by a stand-in node,
    which stops the server with SIGTERM once it has ``stop_after`` answers (None: never)."""
    answers_path = tmp_path / "answers.json"
    node = tmp_path / "python"
    node.write_text(f"#!{sys.executable}\n" + STAND_IN_NODE.format(
        project=str(PROJECT_DIR), count=count, target=target, answers_path=str(answers_path),
        stop_after=stop_after))
    node.chmod(0o700)
    monkeypatch.setenv("ER50_ROS2_PYTHON", str(node))
    server = IkServer(model, "stand_in")
    server.start()
    try:
        server.serve(max_requests=max_requests)
    finally:
        server.close()
    return server, json.loads(answers_path.read_text())


STOPPING = "the IK server is stopping: not solved"
SOLVED = ("ok", "near_singular")


def test_a_burst_beyond_the_queue_is_answered_busy_in_order_never_dropped(
        er50, target, tmp_path, monkeypatch):
    """More than the queue holds at once: those beyond it are answered busy at once (ahead of
    the queued ones' answers); the queue's are solved in arrival order; each answered once
    (then the stand-in stops the server)."""
    server, answers = serve_a_stand_in_burst(er50, target, tmp_path, monkeypatch, None,
                                             stop_after=BURST)
    assert server.answered == BURST
    assert [a["id"] for a in answers if a["status"] != "busy"] == \
        sorted(a["id"] for a in answers if a["status"] != "busy")  # solved in arrival order
    assert Counter(a["id"] for a in answers) == Counter(range(BURST))  # each once
    solved = {a["id"] for a in answers if a["status"] in SOLVED}
    refused = [a for a in answers if a["status"] == "busy"]
    assert set(range(MAX_QUEUED)) <= solved == set(range(BURST)) - {a["id"] for a in refused}
    assert len(solved) == server.solved
    assert refused and len(solved) + len(refused) == BURST and server.busy == len(refused)
    assert all(f"(at most {MAX_QUEUED})" in a["message"] and a["joints_rad"] is None
               for a in refused)


def test_max_requests_solves_exactly_that_many_and_tells_the_rest_it_stops(
        er50, target, tmp_path, monkeypatch):
    """--max-requests 10 against a burst of 1000: exactly 10 solved (the first ten); once ten
    are solved or waiting, every other request read is answered busy, the server stopping."""
    server, answers = serve_a_stand_in_burst(er50, target, tmp_path, monkeypatch, 10)
    ids = [a["id"] for a in answers]
    assert sorted(ids) == list(range(len(ids)))  # every one read is answered, once
    solved = [a["id"] for a in answers if a["status"] in SOLVED]
    assert solved == list(range(10)) and server.solved == 10
    others = [a for a in answers if a["status"] not in SOLVED]
    assert others and all(a["status"] == "busy" and a["message"] == STOPPING for a in others)
    assert server.answered == len(answers) and server.busy == len(others)


def test_requests_still_waiting_when_the_server_stops_are_told(er50, target, tmp_path,
                                                               monkeypatch):
    """Stopped by SIGTERM (Ctrl-C is SIGINT, handled alike) with requests waiting: each is
    answered busy, the server stopping; none dropped. Each solve takes 5 ms here, so the
    queue is still full when the signal comes."""
    class SlowModel:  # the robot, solving slower
        def __getattr__(self, name):
            return getattr(er50, name)

        def ik(self, *args, **kwargs):
            time.sleep(0.005)
            return er50.ik(*args, **kwargs)

    server, answers = serve_a_stand_in_burst(SlowModel(), target, tmp_path, monkeypatch, None,
                                             MAX_QUEUED, stop_after=1)
    assert sorted(a["id"] for a in answers) == list(range(MAX_QUEUED))  # each once
    stopping = [a for a in answers if a["status"] not in SOLVED]
    assert stopping and all(a["status"] == "busy" and a["message"] == STOPPING
                            for a in stopping)
    assert server.solved + len(stopping) == server.answered == MAX_QUEUED


# ------------------------------------------------------------------ the DDS transport
def test_localhost_discovery_gets_the_loopback_profile(monkeypatch):
    for name in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS",
                 "RMW_IMPLEMENTATION", "FASTDDS_DEFAULT_PROFILES_FILE",
                 "FASTRTPS_DEFAULT_PROFILES_FILE"):
        monkeypatch.delenv(name, raising=False)
    for given in ({}, {"ROS_LOCALHOST_ONLY": "1"}, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
                  {"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}):
        env = node_environment(given)
        assert env["FASTDDS_DEFAULT_PROFILES_FILE"] == str(LOOPBACK_PROFILE), given
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT", given
        again = node_environment(env)  # a node's child keeps it
        assert [again[k] for k in KEYS] == [env[k] for k in KEYS]
    told = [({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, "SUBNET"),
            ({"ROS_LOCALHOST_ONLY": "0"}, "SUBNET"),
            ({"FASTDDS_DEFAULT_PROFILES_FILE": "/mine.xml"}, "LOCALHOST"),
            ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}, "LOCALHOST"),
            ({"ROS_STATIC_PEERS": "192.0.2.7"}, "LOCALHOST"),
            ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, "LOCALHOST")]
    for given, discovery in told:
        env = node_environment(given)
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == discovery, given
        assert env.get("FASTDDS_DEFAULT_PROFILES_FILE") == given.get(
            "FASTDDS_DEFAULT_PROFILES_FILE"), given


def test_the_loopback_profile_has_udp_on_127_0_0_1_only_and_no_builtin_transports():
    ns = {"d": "http://www.eprosima.com"}
    root = ElementTree.parse(LOOPBACK_PROFILE).getroot()
    udp = [t for t in root.iterfind(".//d:transport_descriptor", ns)
           if t.findtext("d:type", namespaces=ns) == "UDPv4"]
    assert [[a.text for a in t.iterfind("d:interfaceWhiteList/d:address", ns)]
            for t in udp] == [["127.0.0.1"]]
    participant = root.find(".//d:participant[@is_default_profile='true']/d:rtps", ns)
    assert participant.findtext("d:useBuiltinTransports", namespaces=ns) == "false"
    used = {t.text for t in participant.iterfind("d:userTransports/d:transport_id", ns)}
    assert udp[0].findtext("d:transport_id", namespaces=ns) in used
    assert participant.find("d:builtin/d:metatrafficMulticastLocatorList", ns) is None


def udp_addresses(pid: int) -> list[str]:
    """The local addresses (IPv4 dotted, or IPv6 hex) of the UDP sockets ``pid`` holds."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    found = []
    for table in ("udp", "udp6"):
        for line in open(f"/proc/{pid}/net/{table}").read().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                address = fields[1].split(":")[0]
                found.append(".".join(str(b) for b in bytes.fromhex(address)[::-1])
                             if table == "udp" else address)
    return found


# ------------------------------------------------------------------ on a ROS 2 graph
@pytest.fixture(scope="module")
def ik_server(ros2_domain):
    server = subprocess.Popen([sys.executable, "main.py", "ros2-ik-server", "--robot", "er50",
                               "--name", NAME], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, cwd=PROJECT_DIR)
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


@pytest.mark.ros2
def test_the_server_answers_the_nearest_in_limit_solution_and_its_status(er50, ik_server,
                                                                        target, tmp_path):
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
        json.dumps({"id": True, **target}),
        "[" * 1500,
        "[" * 100_000,
        json.dumps({"id": "after", **target}),  # still served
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
    far, missing, big, garbage, boolean, nested, deeper, after = (
        a["response"] for a in answers[len(joints):])
    assert far["id"] == "far" and far["status"] == "unreachable" and far["joints_rad"] is None
    assert missing["status"] == "bad_request"
    assert "position_m must be a list of 3 numbers" in missing["message"]
    assert big["status"] == "bad_request" and "at most 4096" in big["message"]
    assert garbage["status"] == "bad_request" and "not JSON" in garbage["message"]
    assert boolean["id"] is None and "id must be null, a string or a finite number, got " \
        "true" == boolean["message"]
    assert nested["status"] == "bad_request" and "nested too deep" in nested["message"]
    assert deeper["status"] == "bad_request" and "at most 4096" in deeper["message"]
    assert after["id"] == "after" and after["status"] in ("ok", "near_singular")
    assert ik_server.poll() is None


@pytest.mark.ros2
def test_a_burst_from_a_depth_1000_client_is_answered_whole(ik_server, target,
                                                              tmp_path):
    requests = ["#burst"] + [json.dumps({"id": k, **target}) for k in range(BURST)]
    client = start_ik_client(tmp_path, NAME, requests)
    try:
        client.wait_for(BURST, timeout_s=90)
    finally:
        client.stop()
    answers = client.messages()  # with a line for any answer no request waited for
    statuses = Counter(a["response"]["status"] if a["response"] else "lost" for a in answers)
    print(f"{BURST} back-to-back requests: {dict(statuses)}")
    assert [a["id"] for a in answers] == list(range(BURST))  # no answer without a request
    assert set(statuses) <= {"ok", "near_singular", "busy"}, statuses  # none lost
    assert statuses["ok"] + statuses["near_singular"] >= MAX_QUEUED


@pytest.mark.ros2
def test_the_servers_node_binds_its_udp_sockets_to_loopback_only(ik_server):
    children = open(f"/proc/{ik_server.pid}/task/{ik_server.pid}/children").read().split()
    assert len(children) == 1, children
    addresses = udp_addresses(int(children[0]))
    assert addresses and set(addresses) == {"127.0.0.1"}, addresses
