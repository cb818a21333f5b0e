"""Fixtures shared by the whole suite."""

import pytest

from robot_model import load_robot


@pytest.fixture(scope="session")
def er50():
    return load_robot("er50")


@pytest.fixture(scope="session")
def leg():
    return load_robot("leg")
