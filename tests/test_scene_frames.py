"""The 3D view's link frames by numpy (er50_gui.scene.link_frames) are the toolbox's
``fkine_all``: the base and each link's frame, DH and MDH, with a base and a tool set."""

from __future__ import annotations

import numpy as np
import pytest
from robot_files import ur5_joints, write_robot

from er50_gui.scene import link_frames, robot_picture
from robot_model import load_robot


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    directory = tmp_path_factory.mktemp("robots")
    ur5 = write_robot(directory, "ur5", ur5_joints(), convention="dh",
                      base=([0.1, -0.2, 0.3], [10, 20, 30]), tool=([0, 0, 0.1], [0, 90, 0]))
    return {"er50": "er50", "leg": "leg", "ur5 (DH, base, tool)": ur5}


@pytest.mark.parametrize("name", ["er50", "leg", "ur5 (DH, base, tool)"])
def test_link_frames_are_the_toolbox_fkine_all(name, robots):
    model = load_robot(robots[name])
    rng = np.random.default_rng(21)
    for q in rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(50, model.n)):
        ours = link_frames(model.spec, q)
        theirs = np.asarray(model.robot.fkine_all(q).A)
        assert ours.shape == theirs.shape == (model.n + 1, 4, 4)
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12)
        picture = robot_picture(model, q)
        np.testing.assert_allclose(picture.tcp, model.fk(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(picture.points[-1], model.fk(q)[:3, 3], rtol=0, atol=1e-12)
