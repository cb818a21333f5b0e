"""The flange's force/torque sensor in recordings: geometry_msgs/WrenchStamped on
/flange/wrench, one per sample on an output that has a sensor (the sim), read back with
readers we did not write (rosbags, mcap-ros2-support) and compared with the sensor's own
readings, in this process and from the window's output in its child process."""

from __future__ import annotations

import numpy as np
from recording_reader import read_mcap_ros2, read_rosbags, rosbags_types, stamp_ns

from recording import schemas
from recording.recorder import Recorder
from trajectory_planner import plan_movej
from units import deg_to_rad


def _plan(model):
    return plan_movej(model, model.home, model.home + deg_to_rad([10, 8, -6, 5, 10, 15]))\
        .trajectory


def _wrenches(topic):
    return (np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for _, m in topic]),
            np.array([[m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z]
                      for _, m in topic]))


def test_the_sim_s_wrench_is_recorded_at_every_sample_as_the_sensor_read_it(tmp_path, er50):
    from outputs.pybullet.sim_output import SimOutput

    trajectory = _plan(er50)
    output = SimOutput(er50)
    output.open(start_q=trajectory.q[0])
    path = tmp_path / "wrench.mcap"
    recorder = Recorder(path, er50.spec, output="sim")
    output.observe(recorder)
    read = []  # the sensor's readings, taken after each sample from the output itself
    try:
        result = output.stream(trajectory, sleep=lambda s: None, on_sample=lambda k, t, q:
                               read.append(output.wrench()))
    finally:
        output.observe(None)
        output.close()
    recorder.close("completed")
    assert result.ok and len(read) == len(trajectory)
    assert rosbags_types(path)["/flange/wrench"] == schemas.WRENCH_STAMPED
    for topics in (read_rosbags(path), read_mcap_ros2(path)):
        wrench = topics["/flange/wrench"]
        assert len(wrench) == len(topics["/joint_states"]) == len(trajectory)
        assert {m.header.frame_id for _, m in wrench} == {"flange"}
        stamps = [stamp_ns(m.header.stamp) for _, m in wrench]
        assert np.all(np.diff(stamps) > 0) and stamps == [t for t, _ in wrench]
        force, torque = _wrenches(wrench)
        np.testing.assert_array_equal(force, [r.force_n for r in read])
        np.testing.assert_array_equal(torque, [r.torque_nm for r in read])
    assert np.abs(force).max() > 0.0  # the flange's inertia while it accelerates


def _read_in_this_process(model, trajectory):
    """The sensor's readings after each sample of ``trajectory`` on a sim in this process."""
    from outputs.pybullet.sim_output import SimOutput

    output = SimOutput(model)
    output.open(start_q=trajectory.q[0])
    read = []
    try:
        output.stream(trajectory, sleep=lambda s: None,
                      on_sample=lambda k, t, q: read.append(output.wrench()))
    finally:
        output.close()
    return (np.array([r.force_n for r in read]), np.array([r.torque_nm for r in read]))


def test_the_window_s_sim_in_its_process_records_its_wrench(tmp_path, er50):
    from outputs.process_output import ProcessOutput

    trajectory = _plan(er50)
    output = ProcessOutput("sim", er50)
    path = tmp_path / "child.mcap"
    try:
        output.open(start_q=trajectory.q[0])
        recorder = Recorder(path, er50.spec, output="sim")
        output.observe(recorder)
        assert output.stream(trajectory).ok
        output.observe(None)
        recorder.close("completed")
    finally:
        output.close()
    topics = read_rosbags(path)
    wrench, readings = topics["/flange/wrench"], topics["/joint_states"]
    assert len(wrench) == len(readings) == len(trajectory)
    # The simulation steps by the samples' times, not the wall clock: the child's sensor
    # reads what a sim in this process reads for the same samples.
    force, torque = _wrenches(wrench)
    expected_force, expected_torque = _read_in_this_process(er50, trajectory)
    np.testing.assert_allclose(force, expected_force, atol=1e-9)
    np.testing.assert_allclose(torque, expected_torque, atol=1e-9)
