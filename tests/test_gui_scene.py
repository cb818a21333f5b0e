"""The 3D view (headless, Agg): millimetres as everywhere else; a frame in motion is a blit."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from er50_gui.scene_artist import SceneArtist


@pytest.fixture
def view(er50):
    figure = Figure(figsize=(5.4, 4.2), dpi=80)
    canvas = FigureCanvasAgg(figure)
    artist = SceneArtist(figure)
    artist.attach(canvas)
    artist.set_robot(er50)
    return artist


def test_the_view_is_in_millimetres(er50, view):
    q = er50.home + 0.2
    tcp_m = er50.fk(q)[:3, 3]
    view.update(q, target=tcp_m, path=np.array([tcp_m, tcp_m + 0.1]))
    view.draw()
    links = np.array(view.links.get_data_3d())
    np.testing.assert_allclose(links[:, -1], tcp_m * 1000, atol=1e-6)
    np.testing.assert_allclose(np.array(view.path.get_data_3d())[:, 1], (tcp_m + 0.1) * 1000)
    np.testing.assert_allclose(np.array(view.target_mark.get_data_3d())[:, 0], tcp_m * 1000)
    axes = view.axes
    assert [axes.get_xlabel(), axes.get_ylabel(), axes.get_zlabel()] == \
        ["X [mm]", "Y [mm]", "Z [mm]"]
    low, high = axes.get_xlim()
    assert low < tcp_m[0] * 1000 < high and high - low > 2000  # the ER50 reaches ~2 m


def test_a_frame_in_motion_a_new_target_or_plan_is_a_blit_and_a_path_file_a_full_draw(
        er50, view):
    """A new plan comes as a held motion starts: blitted, never a full draw that would
    stall the window's loop (and its deadman) then; new waypoints (a path file) are."""
    poses = er50.fk(er50.home + np.linspace(0, 0.3, 20)[:, None])
    path = poses[:, :3, 3]
    view.update(er50.home, path=path)
    view.draw()
    assert view.full_draws == 1
    for k in range(1, 20):
        view.update(er50.home + 0.3 * k / 19, target=poses[k], path=path, trace=path[:k + 1])
        view.draw()
    assert view.full_draws == 1 and view.frames_drawn == 20
    view.update(er50.home, path=path[::-1])
    view.draw()
    assert view.full_draws == 1
    np.testing.assert_allclose(np.array(view.path.get_data_3d()).T, path[::-1] * 1000)
    view.update(er50.home, path=path[::-1], waypoints=path[::4])
    view.draw()
    assert view.full_draws == 2


def test_the_sensors_marks_are_drawn_in_millimetres(er50, view):
    """The touches found (markers) and a corrected work object's frame (its axes)."""
    from er50_gui.controllers.sensors import Marks

    found = np.array([[1.3, -0.3, 0.31], [1.4, -0.2, 0.31]])
    frame = np.eye(4)
    frame[:3, 3] = [1.303, -0.3, 0.3]
    view.update(er50.home, marks=Marks(found, (frame,)))
    view.draw()
    np.testing.assert_allclose(np.array(view.found_points.get_data_3d()).T, found * 1000)
    segments = view.sensed_segments
    assert segments.shape == (3, 2, 3)
    np.testing.assert_allclose(segments[:, 0], [[1303, -300, 300]] * 3, atol=1e-9)
    full = view.full_draws
    view.update(er50.home, marks=None)  # cleared (the next run): a full draw without them
    view.draw()
    assert view.full_draws == full + 1 and len(view.sensed_segments) == 0
    assert len(view.found_points.get_data_3d()[0]) == 0
