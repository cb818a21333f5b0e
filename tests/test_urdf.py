"""The generated URDFs: committed files current, FK equal to the model's in PyBullet.

PyBullet is the independent implementation here: it parses the URDF itself
and composes the link frames with its own code (it stores poses in single
precision, hence errors of ~1e-7 against a 1e-6 bound).
"""

from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from robot_files import joint, write_robot

from kinematics.spec import load_spec
from kinematics.urdf_export import default_urdf_path, link_names, urdf_text, write_urdf
from outputs.pybullet import bullet
from outputs.pybullet.bullet import pybullet
from robot_model import load_robot

PROJECT = default_urdf_path(load_spec("er50")).parent.parent
TOLERANCE_M = 1e-6
TOLERANCE_RAD = 1e-6


class UrdfInBullet:
    """A URDF loaded in a DIRECT client; ``tcp(q)`` is PyBullet's world -> tool0."""

    def __init__(self, model, path):
        self.client = bullet.connect()
        self.robot = bullet.load_robot_body(self.client, path, model.joint_names)

    def tcp(self, q) -> np.ndarray:
        bullet.set_joints(self.robot, q)
        state = pybullet.getLinkState(self.robot.body, self.robot.tool_index,
                                      computeForwardKinematics=True,
                                      physicsClientId=self.client)
        transform = np.eye(4)
        transform[:3, :3] = np.reshape(pybullet.getMatrixFromQuaternion(state[5]), (3, 3))
        transform[:3, 3] = state[4]
        return transform

    def close(self):
        pybullet.disconnect(self.client)


def pose_errors(expected, actual) -> tuple[float, float]:
    position = float(np.linalg.norm(expected[:3, 3] - actual[:3, 3]))
    cosine = (np.trace(expected[:3, :3].T @ actual[:3, :3]) - 1) / 2
    return position, float(math.acos(np.clip(cosine, -1.0, 1.0)))


def dh_arm_with_base_and_tool(directory):
    """A standard-DH arm with offsets, a turned base and a tool: every transform in play."""
    joints = [joint("waist", 0.15, -90, 0.5, (-160, 160), 10),
              joint("shoulder", 0.7, 0, 0.05, (-100, 100), -90),
              joint("elbow", 0.1, 90, 0.0, (-120, 160), 0),
              joint("wrist_roll", 0.0, -90, 0.6, (-180, 180), 0),
              joint("wrist_pitch", 0.0, 90, 0.0, (-110, 110), 0),
              joint("flange_roll", 0.05, 0, 0.12, (-270, 270), 30)]
    return write_robot(directory, "dh_arm", joints, convention="dh",
                       base=((0.3, -0.2, 0.1), (5, -10, 30)), tool=((0.02, 0.0, 0.15), (0, 45, 90)),
                       home_deg=[0, 0, 30, 0, 40, 0])


@pytest.mark.parametrize("robot", ["er50", "leg", "panda"])
def test_committed_urdf_matches_its_yaml(robot):
    """The same elements, attributes and text as the file the YAML makes now, numbers within
    a relative 1e-12: another CPU's libm may print an inertia's last digit differently."""
    spec = load_spec(robot)
    committed = default_urdf_path(spec)
    difference = xml_difference(ET.fromstring(committed.read_text()),
                                ET.fromstring(urdf_text(spec)))
    assert difference is None, (f"{committed} is stale ({difference}): run 'python main.py "
                                f"urdf --robot {robot}' and commit it")


def xml_difference(a, b, where="") -> str | None:
    """Where two XML trees differ beyond round-off in their numbers (None: they agree)."""
    where = f"{where}/{a.tag}"
    if a.tag != b.tag or sorted(a.attrib) != sorted(b.attrib) or len(a) != len(b):
        return f"{where}: {a.tag} {sorted(a.attrib)} with {len(a)} children against " \
               f"{b.tag} {sorted(b.attrib)} with {len(b)}"
    for key in a.attrib:
        if not same_words(a.attrib[key], b.attrib[key]):
            return f"{where}@{key}: {a.attrib[key]!r} against {b.attrib[key]!r}"
    if not same_words(a.text or "", b.text or ""):
        return f"{where}: text {a.text!r} against {b.text!r}"
    for child_a, child_b in zip(a, b):
        found = xml_difference(child_a, child_b, where)
        if found is not None:
            return found
    return None


def same_words(a: str, b: str) -> bool:
    """Equal words, numbers equal within a relative 1e-12 (and 1e-15 absolute)."""
    words_a, words_b = a.split(), b.split()
    if len(words_a) != len(words_b):
        return False
    for x, y in zip(words_a, words_b):
        try:
            if not math.isclose(float(x), float(y), rel_tol=1e-12, abs_tol=1e-15):
                return False
        except ValueError:
            if x != y:
                return False
    return True


def test_the_urdf_comparison_tells_round_off_from_a_change():
    base = '<robot name="r"><link name="a"><inertia ixx="0.79722902169019"/></link></robot>'
    assert xml_difference(ET.fromstring(base), ET.fromstring(
        base.replace("0.79722902169019", "0.7972290216901903"))) is None
    for changed in (base.replace("0.79722902169019", "0.7972290217"),
                    base.replace('name="a"', 'name="b"'),
                    base.replace("</link>", "</link><link/>")):
        assert xml_difference(ET.fromstring(base),
                              ET.fromstring(changed)) is not None


@pytest.fixture(scope="module", params=["er50", "leg", "dh_arm"])
def robot_in_bullet(request, tmp_path_factory):
    if request.param == "dh_arm":
        model = load_robot(dh_arm_with_base_and_tool(tmp_path_factory.mktemp("dh")))
        path = write_urdf(model.spec, tmp_path_factory.mktemp("urdf") / "dh_arm.urdf")
    else:
        model = load_robot(request.param)
        path = default_urdf_path(model.spec)
    loaded = UrdfInBullet(model, path)
    yield model, loaded
    loaded.close()


@settings(derandomize=True, max_examples=150, deadline=None)
@given(fractions=st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6))
def test_urdf_fk_equals_model_fk_in_pybullet(robot_in_bullet, fractions):
    model, loaded = robot_in_bullet
    q = model.limits[:, 0] + np.array(fractions[: model.n]) * np.diff(model.limits, axis=1)[:, 0]
    position, angle = pose_errors(model.fk(q), loaded.tcp(q))
    assert position <= TOLERANCE_M
    assert angle <= TOLERANCE_RAD


@pytest.mark.parametrize("robot", ["er50", "leg", "panda"])
def test_urdf_names_limits_and_inertias(robot):
    spec = load_spec(robot)
    root = ET.fromstring(urdf_text(spec))
    links = [link.get("name") for link in root.iter("link")]
    assert tuple(links) == link_names(spec)
    assert links[0] == "base_link" and links[-1] == "tool0"
    moving = [j for j in root.iter("joint") if j.get("type") == "revolute"]
    assert [j.get("name") for j in moving] == [j.name for j in spec.joints]
    for element, joint_spec in zip(moving, spec.joints, strict=True):
        limit = element.find("limit")
        assert float(limit.get("lower")) == joint_spec.lower
        assert float(limit.get("upper")) == joint_spec.upper
        assert float(limit.get("velocity")) == joint_spec.max_speed
        assert float(limit.get("effort")) > 0
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if link.get("name") == "base_link":
            assert inertial is None  # KDL (robot_state_publisher) rejects a root inertia
            continue
        assert float(inertial.find("mass").get("value")) > 0
        values = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
        tensor = np.array([[values["ixx"], values["ixy"], values["ixz"]],
                           [values["ixy"], values["iyy"], values["iyz"]],
                           [values["ixz"], values["iyz"], values["izz"]]])
        principal = np.linalg.eigvalsh(tensor)
        assert principal.min() > 0
        # A physical inertia obeys the triangle inequality of its principal moments.
        assert principal[0] + principal[1] >= principal[2] * (1 - 1e-9)


def test_arm_mass_is_plausible():
    root = ET.fromstring(urdf_text(load_spec("er50")))
    total = sum(float(m.get("value")) for m in root.iter("mass"))
    assert 150 < total < 1500  # an ER50-class arm weighs a few hundred kg


def test_cli_writes_the_urdf(tmp_path):
    out = tmp_path / "leg.urdf"
    done = subprocess.run([sys.executable, "main.py", "urdf", "--robot", "leg", "--out", str(out)],
                          cwd=PROJECT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert out.read_text() == urdf_text(load_spec("leg"))  # the generator's text, as written


def test_cli_unknown_robot_is_one_error_line():
    done = subprocess.run([sys.executable, "main.py", "urdf", "--robot", "nosuch"], cwd=PROJECT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith("error: unknown robot 'nosuch'")
    assert len(done.stderr.splitlines()) == 1
