"""Shared pieces of the kinematics-lab tests: extra robot files and one derivation cache.

Deriving the ER50 takes seconds, so every lab test of a session shares one
cache directory (removed at exit) and each robot is derived once.
"""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from pathlib import Path

import numpy as np
import yaml

from kinematics.spec import ROBOTS_DIR
from lab.cache import APP_DIR_NAME, DerivationCache
from lab.derivation import derive
from robot_model import load_robot

SESSION_CACHE_HOME = Path(tempfile.mkdtemp(prefix="lab-tests-"))
atexit.register(shutil.rmtree, SESSION_CACHE_HOME, ignore_errors=True)
SESSION_CACHE = DerivationCache(SESSION_CACHE_HOME / APP_DIR_NAME / "lab")
ROBOT_FILES_DIR = SESSION_CACHE_HOME / "robots"

# Puma 560 in standard DH (Corke, Robotics Toolbox "Puma560": a, d, alpha), with
# a base and a tool that are neither identity nor axis-aligned.
PUMA_DH = {
    "name": "Puma 560 (DH)",
    "kind": "arm",
    "convention": "dh",
    "joints": [
        {"name": "j1", "a_m": 0.0, "alpha_deg": 90, "d_m": 0.0, "limits_deg": [-160, 160]},
        {"name": "j2", "a_m": 0.4318, "alpha_deg": 0, "d_m": 0.0, "limits_deg": [-110, 110]},
        {"name": "j3", "a_m": 0.0203, "alpha_deg": -90, "d_m": 0.15005,
         "limits_deg": [-135, 135]},
        {"name": "j4", "a_m": 0.0, "alpha_deg": 90, "d_m": 0.4318, "limits_deg": [-266, 266]},
        {"name": "j5", "a_m": 0.0, "alpha_deg": -90, "d_m": 0.0, "limits_deg": [-100, 100]},
        {"name": "j6", "a_m": 0.0, "alpha_deg": 0, "d_m": 0.0, "limits_deg": [-266, 266]},
    ],
    "base": {"xyz_m": [0.1, -0.2, 0.65], "rpy_deg": [5, -10, 30]},
    "tool": {"xyz_m": [0.01, 0.02, 0.15], "rpy_deg": [0, 90, 15]},
    "home_deg": [0, 30, -20, 0, 40, 0],
}


def _with_speeds(robot: dict) -> dict:
    for joint in robot["joints"]:
        joint.setdefault("max_speed_deg_s", 180)
    return robot


def write_robot(name: str, robot: dict) -> Path:
    ROBOT_FILES_DIR.mkdir(parents=True, exist_ok=True)
    path = ROBOT_FILES_DIR / f"{name}.yaml"
    path.write_text(yaml.safe_dump(_with_speeds(robot), sort_keys=False))
    return path


def er50_with_base_and_tool() -> dict:
    """The shipped ER50 (MDH) on a tilted, shifted base with an angled tool."""
    robot = yaml.safe_load((ROBOTS_DIR / "er50.yaml").read_text())
    robot["name"] = "ER50 on a stand"
    robot["base"] = {"xyz_m": [0.3, -0.1, 0.5], "rpy_deg": [3, 7, -20]}
    robot["tool"] = {"xyz_m": [0.05, 0.0, 0.25], "rpy_deg": [0, 45, 10]}
    return robot


def er50_with_j5_offset() -> dict:
    """The shipped ER50 with theta_offset_deg 90 on joint_5: its wrist is singular at +-90 deg."""
    robot = yaml.safe_load((ROBOTS_DIR / "er50.yaml").read_text())
    robot["name"] = "ER50 with J5 offset"
    robot["joints"][4]["theta_offset_deg"] = 90
    return robot


@functools.cache
def robot_path(name: str) -> str:
    """A shipped robot's name, or the path of an extra test robot written once."""
    if name == "puma_dh":
        return str(write_robot(name, PUMA_DH))
    if name == "er50_base_tool":
        return str(write_robot(name, er50_with_base_and_tool()))
    if name == "er50_j5_offset":
        return str(write_robot(name, er50_with_j5_offset()))
    return name


@functools.cache
def model(name: str):
    return load_robot(robot_path(name))


def derivation(name: str):
    return derive(model(name), SESSION_CACHE)


def random_configurations(seed: int, n: int, count: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (count, n))
