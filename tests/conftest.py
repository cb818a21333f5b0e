"""Fixtures shared by the whole suite."""

import pytest

# Real processes for the tests live in modules of their own: a virtual X screen
# (Xvfb) for the real-window tests, ROS (master, recorder, robot_state_publisher).
from display_fixtures import artifacts_dir, xvfb_display  # noqa: F401
from monitor_fixtures import monitor  # noqa: F401
from ros2_fixtures import controller, ros2_domain, strict_controller  # noqa: F401
from ros_fixtures import own_ros_master, ros_master  # noqa: F401

from robot_model import load_robot


@pytest.fixture(scope="session")
def er50():
    return load_robot("er50")


@pytest.fixture(scope="session")
def leg():
    return load_robot("leg")

