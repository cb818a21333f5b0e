"""Write robot YAML files for tests: arms and legs beyond the shipped ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from kinematics.analytic import ChainClass


def joint(name, a_m, alpha_deg, d_m, limits_deg=(-170, 170), offset_deg=0.0, speed=180.0):
    return {"name": name, "a_m": float(a_m), "alpha_deg": float(alpha_deg), "d_m": float(d_m),
            "theta_offset_deg": float(offset_deg), "limits_deg": [float(v) for v in limits_deg],
            "max_speed_deg_s": float(speed)}


def write_robot(directory: Path, name: str, joints: list[dict], convention="mdh", kind="arm",
                base=None, tool=None, home_deg=None) -> Path:
    if home_deg is None:
        home_deg = [float(np.mean(j["limits_deg"])) for j in joints]
    document = {"name": name, "kind": kind, "convention": convention, "joints": joints,
                "home_deg": [float(v) for v in home_deg]}
    if base is not None:
        document["base"] = frame(base)
    if tool is not None:
        document["tool"] = frame(tool)
    path = Path(directory) / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def frame(xyz_rpy):
    return {"xyz_m": [float(v) for v in xyz_rpy[0]], "rpy_deg": [float(v) for v in xyz_rpy[1]]}


def toolbox_dh_robot_joints(robot, limits_deg=None) -> list[dict]:
    """Joints of a toolbox DH model, read from its link objects (the independent source)."""
    joints = []
    for i, link in enumerate(robot.links):
        limits = limits_deg[i] if limits_deg is not None else np.rad2deg(link.qlim)
        joints.append(joint(f"joint_{i + 1}", link.a, np.rad2deg(link.alpha), link.d, limits,
                            np.rad2deg(link.offset)))
    return joints


def ur5_joints(limits_deg=(-180, 180)) -> list[dict]:
    """Universal Robots UR5, standard DH as Universal Robots publishes it (axes 2 || 3 || 4,
    axes 4, 5 and 5, 6 meeting)."""
    d = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
    a = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
    alpha = [90.0, 0.0, 0.0, 90.0, -90.0, 0.0]
    return [joint(f"joint_{i + 1}", a[i], alpha[i], d[i], limits_deg) for i in range(6)]


def offset_wrist_joints(limits_deg=(-180, 180)) -> list[dict]:
    """A three-parallel arm whose wrist axes 5 and 6 do not meet (a5 != 0: the quartic case
    of the class), dimensions of the Kinova Gen3 lite's size; not a vendor's table."""
    d = [0.2433, 0.03, 0.02, 0.105, 0.057, 0.235]
    a = [0.0, 0.28, 0.245, 0.0, 0.04, 0.0]
    alpha = [90.0, 0.0, 0.0, 90.0, 90.0, 0.0]
    return [joint(f"joint_{i + 1}", a[i], alpha[i], d[i], limits_deg) for i in range(6)]


def random_arm(rng, kind: ChainClass):
    """(alpha_deg, a_m, d_m) of a standard-DH arm of the class (6R; 3R for POSITION_3R),
    random dimensions."""
    def length(low=0.05, high=0.5):
        return float(rng.uniform(low, high) * rng.choice([-1, 1]))

    def right():
        return float(rng.choice([90.0, -90.0]))

    if kind is ChainClass.THREE_PARALLEL:  # axes 2 || 3 || 4: alpha2 = alpha3 = 0
        alpha = [right(), 0.0, 0.0, right(), right(), 0.0]
        offset_wrist = rng.random() < 0.5  # axes 5, 6 not meeting: the quartic (rank 2)
        a = [float(rng.choice([0.0, length()])), length(0.2, 0.6), length(0.2, 0.6),
             float(rng.choice([0.0, length()])), length() if offset_wrist else 0.0, 0.0]
        d = [length(0.05, 0.4), length(), 0.0, length(), length(), length()]
    elif kind is ChainClass.THREE_PARALLEL_REVERSED:  # axes 3 || 4 || 5
        alpha = [right(), right(), 0.0, 0.0, right(), 0.0]
        a = [length(), length(), length(0.2, 0.6), length(0.2, 0.6), length(), 0.0]
        d = [length(0.05, 0.4), length(), length(), length(), length(), length()]
    elif kind is ChainClass.SPHERICAL_WRIST:  # axes 4, 5, 6 meet (a4 = a5 = d5 = 0)
        alpha = [right(), float(rng.choice([0.0, right()])), right(), right(), right(), 0.0]
        a = [length(), length(0.2, 0.8), length(), 0.0, 0.0, 0.0]
        d = [length(0.05, 0.4), length(), length(), length(0.2, 0.8), 0.0, length()]
    elif kind is ChainClass.POSITION_3R:  # a leg or a 3R arm placing a point
        alpha = [right(), float(rng.choice([0.0, right()])), 0.0]
        a = [length(), length(0.2, 0.6), length(0.2, 0.6)]
        d = [length(0.05, 0.4), length(), length()]
    else:  # SPHERICAL_BASE: axes 1, 2, 3 meet (a1 = a2 = d2 = 0), an offset wrist
        alpha = [right(), right(), right(), right(), right(), 0.0]
        a = [0.0, 0.0, length(), length(), length(), 0.0]
        d = [length(0.05, 0.4), 0.0, length(0.2, 0.6), length(), length(), length()]
    return alpha, a, d


def write_random_arm(directory, rng, kind: ChainClass, name: str = "arm"):
    """A random 6R arm of the class with random offsets, base and tool, written as a DH
    robot file: (its path, (alpha_deg, a_m, d_m)). The tests of every solver draw alike."""
    alpha, a, d = random_arm(rng, kind)
    offsets = rng.choice([0.0, 90.0, -90.0, 30.0], size=6)
    joints = [joint(f"joint_{i + 1}", a[i], alpha[i], d[i], (-180, 180), offsets[i])
              for i in range(6)]
    base = (rng.uniform(-1, 1, 3), rng.uniform(-180, 180, 3))
    tool = (rng.uniform(-0.2, 0.2, 3), rng.uniform(-180, 180, 3))
    path = write_robot(directory, name, joints, convention="dh", base=base, tool=tool,
                       home_deg=[0.0] * 6)
    return path, (alpha, a, d)
