"""Robot files: every mistake is named with its file, key and what is allowed."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from errors import RobotFileError
from kinematics.spec import ROBOTS_DIR, load_spec, robot_names


def shipped(name):
    return yaml.safe_load((ROBOTS_DIR / f"{name}.yaml").read_text())


def write(tmp_path, document, text=None):
    path = tmp_path / "robot.yaml"
    path.write_text(text if text is not None else yaml.safe_dump(document))
    return path


def test_shipped_robots_load():
    assert robot_names() == ["er50", "leg", "panda"]
    er50 = load_spec("er50")
    assert er50.n == 6 and [j.name for j in er50.joints][0] == "joint_1"
    assert er50.joints[2].lower == pytest.approx(np.deg2rad(85))
    leg = load_spec("leg")
    assert leg.joints[1].lower == pytest.approx(-0.5) and leg.joints[2].lower == pytest.approx(-2.0)


def test_default_acceleration_reaches_full_speed_in_half_a_second(tmp_path):
    document = shipped("er50")
    del document["joints"][0]["max_accel_deg_s2"]
    spec = load_spec(write(tmp_path, document))
    assert spec.joints[0].max_accel == pytest.approx(spec.joints[0].max_speed / 0.5)


def mutate(document, path, value):
    target = document
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value


@pytest.mark.parametrize(
    ("path", "value", "expected"),
    [
        (("kind",), "crane", "key 'kind' is 'crane'; allowed: arm, leg"),
        (("convention",), "DH", "key 'convention' is 'DH'; allowed: dh, mdh"),
        (("joints", 0, "limit_deg"), [0, 1], "key 'joints[0].limit_deg' is unknown"),
        (("joints", 1, "d_m"), KeyError, "key 'joints[1].d_m' is missing"),
        (("joints", 2, "a_m"), "0.9", "key 'joints[2].a_m' must be a number"),
        (("joints", 2, "limits_deg"), [250, 85], "lower must be < upper"),
        (("joints", 3, "max_speed_deg_s"), -5, "allowed 1e-06 <= joints[3].max_speed_deg_s"),
        (("joints", 0, "a_m"), 120.0, "allowed -50 <= joints[0].a_m <= 50"),
        (("home_deg",), [0, -60, 20, 0, 60, 0], "joint_3 is 20 deg; allowed 85 <= joint_3 <= 250"),
        (("home_deg",), [0, 0], "key 'home_deg' must be a list of 6 numbers"),
        (("base",), {"xyz": [0, 0, 0]}, "key 'base.xyz' is unknown"),
        (("name",), KeyError, "key 'name' is missing"),
    ],
)
def test_invalid_files_are_named_precisely(tmp_path, path, value, expected):
    document = shipped("er50")
    mutate(document, path, value)
    file = write(tmp_path, document)
    with pytest.raises(RobotFileError) as caught:
        load_spec(file)
    message = str(caught.value)
    assert str(file) in message and expected in message


def test_duplicate_joint_names(tmp_path):
    document = shipped("er50")
    document["joints"][1]["name"] = "joint_1"
    with pytest.raises(RobotFileError, match="repeated: joint_1"):
        load_spec(write(tmp_path, document))


def test_broken_yaml_names_the_line(tmp_path):
    with pytest.raises(RobotFileError, match=r"not valid YAML at line \d"):
        load_spec(write(tmp_path, None, text="name: x\nkind: [arm\n"))


def test_unknown_robot_lists_the_allowed_ones():
    with pytest.raises(RobotFileError, match="allowed: er50, leg, panda"):
        load_spec("kuka")


def test_missing_file():
    with pytest.raises(RobotFileError, match="does not exist"):
        load_spec("/nonexistent/robot.yaml")


# ------------------------------------------------------------------ unnamed joints
def unnamed(document, indices):
    for i in indices:
        del document["joints"][i]["name"]
    return document


def test_joints_without_a_name_are_numbered_from_the_base(tmp_path):
    document = unnamed(shipped("leg"), range(3))  # a file from elsewhere: no names at all
    spec = load_spec(write(tmp_path, document))
    assert [j.name for j in spec.joints] == ["joint_1", "joint_2", "joint_3"]
    # Only the names differ from the shipped file.
    named = load_spec("leg")
    for mine, theirs in zip(spec.joints, named.joints, strict=True):
        assert (mine.a, mine.alpha, mine.d, mine.lower, mine.upper) == \
            (theirs.a, theirs.alpha, theirs.d, theirs.lower, theirs.upper)


def test_a_name_given_is_kept_beside_numbered_ones(tmp_path):
    document = shipped("er50")
    for i, joint in enumerate(document["joints"]):
        joint["name"] = f"axis{i + 1}"
    unnamed(document, [1, 4])
    spec = load_spec(write(tmp_path, document))
    assert [j.name for j in spec.joints] == ["axis1", "joint_2", "axis3", "axis4", "joint_5",
                                             "axis6"]


def test_a_number_given_to_another_joint_is_a_duplicate(tmp_path):
    document = unnamed(shipped("er50"), [1])  # joint 2 becomes joint_2 ...
    document["joints"][0]["name"] = "joint_2"  # ... which joint 1 already is
    with pytest.raises(RobotFileError, match=r"repeated: joint_2 \(joints\[1\] has no name"):
        load_spec(write(tmp_path, document))


@pytest.mark.parametrize("value", [None, "", "  ", 7, "1st"])
def test_a_name_that_is_given_stays_strict(tmp_path, value):
    document = shipped("er50")
    document["joints"][3]["name"] = value
    with pytest.raises(RobotFileError, match=r"joints\[3\]\.name"):
        load_spec(write(tmp_path, document))


@pytest.mark.parametrize("name", ["er50", "leg"])
def test_the_shipped_files_name_every_joint(name):
    assert all("name" in joint for joint in shipped(name)["joints"])


def test_a_numbered_robot_solves_and_exports(tmp_path):
    from kinematics.urdf_export import urdf_text
    from robot_model import load_robot

    path = write(tmp_path, unnamed(shipped("er50"), range(6)))
    model = load_robot(path)
    assert model.joint_names == tuple(f"joint_{i}" for i in range(1, 7))
    assert model.ik(model.fk(model.home)).status.has_solution
    assert 'joint name="joint_6"' in urdf_text(model.spec)
