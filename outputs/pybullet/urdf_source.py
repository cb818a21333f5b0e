"""Which URDF an output loads, and the proof that it describes the model.

* No URDF given: the committed ``urdf/<robot file stem>.urdf`` is used only
  when its text is exactly :func:`~kinematics.urdf_export.urdf_text` of the
  model's spec. Otherwise (a copy of er50.yaml with another tool, a YAML
  edited without regenerating) a fresh URDF is generated into this user's cache
  (:func:`user_cache.cache_dir`: ``$XDG_CACHE_HOME/er50-controller/urdf``, 0700,
  owner checked, a planted link replaced, never followed), named by the hash of its
  text, and the output's status says so: a URDF that does not match the model is
  never used silently. A robot carrying a cell tool's torch (``tool=``, the sim's
  touch sensing: :mod:`outputs.pybullet.torch`) is always such a generated variant.
* An explicit URDF (a path, or ``package://PKG/rel/path`` resolved through
  rospkg and ``ROS_PACKAGE_PATH``, for every output alike) is the operator's
  and cannot be regenerated: :func:`verify_urdf` compares its tool0 pose in
  PyBullet (DIRECT) with ``model.fk`` at a few configurations spread over the
  joint ranges when the output opens, and refuses it when they differ by more
  than :data:`FK_TOLERANCE_M` or :data:`FK_TOLERANCE_RAD` (PyBullet keeps
  poses in single precision: ~1e-7 for a matching file).
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from errors import InputError
from kinematics.urdf_export import default_urdf_path, urdf_text
from user_cache import cache_dir, read_cache_file, write_cache_file

FK_TOLERANCE_M = 1e-5
FK_TOLERANCE_RAD = 1e-5
# Fractions of each joint's range for the check configurations (with home):
# rows shifted per joint, so no two joints sit at the same fraction.
_CHECK_FRACTIONS = (0.15, 0.4, 0.65, 0.9, 0.3, 0.75)


@dataclass(frozen=True)
class UrdfSource:
    path: Path
    explicit: bool  # given by the operator: verified against the model on open
    note: str | None  # said in the output's status (e.g. "generated a fresh URDF ...")


def resolve_urdf_path(text: str | Path) -> Path:
    """A file path, or ``package://PKG/rel/path`` resolved with rospkg."""
    text = str(text)
    prefix = "package://"
    if not text.startswith(prefix):
        return Path(text)
    package, _, relative = text[len(prefix):].partition("/")
    try:
        import rospkg
    except ImportError:
        raise InputError(f"{text}: package:// paths need rospkg (ROS 1; run 'make setup')") \
            from None
    try:
        root = rospkg.RosPack().get_path(package)
    except rospkg.ResourceNotFound:
        where = os.environ.get("ROS_PACKAGE_PATH", "(ROS_PACKAGE_PATH is not set)")
        raise InputError(f"{text}: ROS package {package!r} not found in {where}") from None
    return Path(root) / relative


def urdf_for(model, urdf: str | Path | None = None, tool=None) -> UrdfSource:
    """The URDF an output of ``model`` loads (see the module docstring); ``tool``: a cell
    tool's flange -> TCP (4, 4) [m] whose torch and wire tip the robot carries
    (:mod:`outputs.pybullet.torch`, always a generated variant)."""
    if urdf is not None:
        path = resolve_urdf_path(urdf)
        if not path.is_file():
            raise InputError(f"URDF file {path} does not exist")
        return UrdfSource(path, True, None if tool is None else
                          "an explicit URDF is loaded as it is: without the tool's torch")
    expected = urdf_text(model.spec)
    committed = default_urdf_path(model.spec)
    if tool is not None:
        from outputs.pybullet.torch import torch_urdf_text

        try:
            expected = torch_urdf_text(expected, tool)
        except ValueError as exc:
            raise InputError(str(exc)) from None
        why = "the robot carries the cell tool's torch"
    else:
        try:
            if committed.read_text() == expected:
                return UrdfSource(committed, False, None)
            why = f"{committed} does not match {Path(model.spec.source).name}"
        except OSError:
            why = f"{committed} does not exist"
    digest = hashlib.sha256(expected.encode()).hexdigest()[:16]
    directory, data = cache_dir("urdf"), expected.encode()
    fresh = directory / f"{committed.stem}-{digest}.urdf"
    if read_cache_file(fresh, len(data)) != data:  # missing, other text, or not a plain file
        write_cache_file(directory, fresh.name, data)
    return UrdfSource(fresh, False, f"{why}; using a URDF generated from the robot file at "
                                    f"{fresh}")


def check_configurations(model) -> np.ndarray:
    """Home and configurations spread over the joint ranges [rad], (k, n)."""
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    rows = [model.home]
    for shift in range(3):
        fractions = np.array([_CHECK_FRACTIONS[(j + 2 * shift) % len(_CHECK_FRACTIONS)]
                              for j in range(model.n)])
        rows.append(lower + fractions * (upper - lower))
    return np.array(rows)


def fk_mismatch(model, path: Path) -> str | None:
    """Why the URDF's tool0 is not the model's TCP (PyBullet DIRECT), or None when it is."""
    from outputs.pybullet import bullet
    from outputs.pybullet.bullet import pybullet

    client = bullet.connect(gui=False)
    try:
        with bullet.errors_as_output_error(f"URDF file {path}"):
            robot = bullet.load_robot_body(client, path, model.joint_names)
            for q in check_configurations(model):
                bullet.set_joints(robot, q)
                state = pybullet.getLinkState(robot.body, robot.tool_index,
                                              computeForwardKinematics=True,
                                              physicsClientId=client)
                rotation = np.reshape(pybullet.getMatrixFromQuaternion(state[5]), (3, 3))
                expected = model.fk(q)
                position = float(np.linalg.norm(np.asarray(state[4]) - expected[:3, 3]))
                cosine = (np.trace(expected[:3, :3].T @ rotation) - 1) / 2
                angle = math.acos(float(np.clip(cosine, -1.0, 1.0)))
                if position > FK_TOLERANCE_M or angle > FK_TOLERANCE_RAD:
                    joints = ", ".join(f"{math.degrees(v):.1f}" for v in q)
                    return (f"URDF file {path} does not describe {model.name}: at joints "
                            f"({joints}) deg its tool0 is {position * 1000:.3f} mm and "
                            f"{math.degrees(angle):.3f} deg from the model's TCP; regenerate "
                            f"it with 'python main.py urdf' or leave out --urdf")
    finally:
        bullet.disconnect(client)
    return None
