"""The one state model the window draws: every controller, and what binds them to the robot.

No tkinter here. The window forwards each event to one controller and
renders the state from here; nothing else holds state the screen shows. A
robot change reaches every controller through the runner's robot listeners:
what belonged to the old robot (solutions, the path, a pose's undo, the
Kinematics tab) is cleared or re-derived, and the operator is told in one
line.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from er50_gui.controllers.guide import GuideController
from er50_gui.controllers.jog import JogController
from er50_gui.controllers.kinematics import KinematicsController
from er50_gui.controllers.live_state import live_state
from er50_gui.controllers.motion_runner import DEFAULT_OUTPUT, MotionRunner, default_make_output
from er50_gui.controllers.operator_log import Level, OperatorLog
from er50_gui.controllers.path import PathController
from er50_gui.controllers.poses import PosesController
from er50_gui.controllers.program import ProgramController, ProgramState
from er50_gui.controllers.recording import RecordingController
from er50_gui.controllers.sensors import (
    ContactReadings,
    LaserReadings,
    SensorController,
    TouchReadings,
)
from er50_gui.controllers.settings import SettingsForm
from er50_gui.controllers.target import TargetController
from motion.stopping import StopKind


class OperatorState:
    def __init__(self, robot: str = "er50", output: str = DEFAULT_OUTPUT, *, poses_file=None,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep,
                 make_output: Callable[[str, object], object] = default_make_output,
                 lab_cache=None, recordings_folder=None, scene=None, sim_pace: str = "real"):
        self.log = OperatorLog(clock)
        self.settings = SettingsForm(self.log)
        self.runner = MotionRunner(self.log, robot, output, clock=clock, sleep=sleep,
                                   make_output=make_output, scene=scene, sim_pace=sim_pace)
        self.target = TargetController(self.log, self.runner, self.settings)
        self.jog = JogController(self.log, self.runner, self.settings)
        self.guide = GuideController(self.log, self.runner, lambda: self.poses)
        self.path = PathController(self.log, self.runner, self.settings)
        self.kinematics = KinematicsController(self.log, self.runner, lab_cache)
        self.program = ProgramController(self.log, self.runner, self.settings, clock=clock,
                                         poses_file=poses_file)
        self.recording = RecordingController(self.log, self.runner, recordings_folder)
        self.program.on_event = self.recording.event
        self.sensors = SensorController([TouchReadings(self.program),  # the Sensor tab
                                         LaserReadings(self._seam_view),
                                         ContactReadings(self._contact_view)])
        self._poses_file = poses_file
        self._poses: PosesController | None = None
        self.runner.robot_listeners.append(self._robot_changed)
        self.runner.motion_listeners.append(self.path.motion_finished)
        self.runner.on_release = self._hold_released
        self.runner.release_kind = self._release_kind
        self.runner.on_stalled = self.program.put_out_arc
        self.jog.frames = self.program.active_frames

    @property
    def poses(self) -> PosesController:
        """The named poses (the file is read when the operator first looks at them)."""
        if self._poses is None:
            if self._poses_file is None:
                from programs.pose_store import POSES_FILE

                self._poses_file = POSES_FILE
            self._poses = PosesController.with_file(self.log, self.runner, self.settings,
                                                    self._poses_file)
        return self._poses

    def start(self) -> None:
        self.runner.start()

    def poll(self) -> None:
        self.runner.poll()
        self.kinematics.poll()
        self.program.poll()
        self.path.poll()

    def wait_idle(self, timeout_s: float = 60.0) -> bool:
        return self.runner.wait_idle(timeout_s)

    def _hold_released(self) -> None:
        """Hold-to-run released (T1, T2): a program or a replay pauses (it can go on), any
        other automatic motion stops; both decelerate along the path."""
        if self.program.state in (ProgramState.RUNNING, ProgramState.WAITING):
            self.program.pause()
        elif self.path.pausable():
            self.path.pause()
        elif self.runner.moving:
            self.runner.stop("Hold to run released")

    def _release_kind(self) -> StopKind:
        """The stop a hold-to-run release makes of the motion starting now (as
        :meth:`_hold_released` does; the runner's worker makes it when the heartbeat stops)."""
        pauses = self.program.state in (ProgramState.RUNNING, ProgramState.WAITING) or \
            self.path.pausable()
        return StopKind.PAUSE if pauses else StopKind.STOP

    def pause(self) -> bool:
        """F10: pauses what runs, a weld program or a path replay."""
        if self.program.state in (ProgramState.RUNNING, ProgramState.WAITING):
            return self.program.pause()
        return self.path.pause()  # says so when nothing runs

    def resume(self) -> bool:
        """F11: resumes what was paused, a weld program or a path replay."""
        if self.program.state is ProgramState.PAUSED:
            return self.program.resume()
        return self.path.resume()

    def stop(self) -> None:
        """The STOP button: halts any motion; a paused or regaining replay (or program) ends."""
        self.program.stop()
        self.jog.stop()
        self.guide.stop()
        self.path.stop()

    def _seam_view(self):
        """The output's latest seam reading (its process's, while tracking), or None."""
        seam_view = getattr(self.runner.output, "seam_view", None)
        return None if seam_view is None else seam_view()

    def _contact_view(self):
        """The output's latest contact-force sample (its process's, while pressing), or None."""
        contact_view = getattr(self.runner.output, "contact_view", None)
        return None if contact_view is None else contact_view()

    def close(self) -> None:
        self.runner.stop()
        self.runner.wait_idle(5.0)  # the motion's last samples reach the recording
        self.recording.stop()
        self.runner.close()
        self.program.close()
        self.kinematics.close()

    def _robot_changed(self, model) -> None:
        cleared = [what for what in (self.target.robot_changed(model),
                                     self.path.robot_changed(model)) if what]
        self.jog.robot_changed(model)
        self.guide.robot_changed(model)
        self.program.robot_changed(model)
        if self._poses is not None:
            self._poses.robot_changed(model)
        what = "X Y Z only" if model.position_only else "X Y Z and roll, pitch, yaw"
        text = (f"{model.name} ready ({model.n} joints, {model.ik_method.title}, targets {what}); "
                "at home.")
        if cleared:
            text += f" Cleared {' and '.join(cleared)} of the previous robot."
        self.log.say(Level.INFO, text)

    def state_dict(self) -> dict:
        """The operator-visible state as plain JSON data (``--state-file``; see docs/window.md)."""
        runner, target, path = self.runner, self.target, self.path
        live = live_state(runner, self.program.active_frames())
        view = target.view
        return {
            "robot": runner.robot_choice,
            "robot_name": None if runner.model is None else runner.model.name,
            "activity": runner.activity.value,
            "output": runner.output_name,
            "output_text": runner.output_text(),
            "status_line": self.log.status_line,
            "status_level": self.log.status_level.value,
            "target_fields": dict(target.texts),
            "field_errors": {**target.errors, **self.settings.errors, **self.guide.errors},
            "setting_fields": dict(self.settings.texts),
            "move_mode": target.mode.value,
            "form_shows_solutions": target.shows_solved(),
            "joint_names": None if live is None else list(live.joint_names),
            "joints_deg": None if live is None else [round(v, 6) for v in live.joints_deg],
            "tcp_mm": None if live is None else [round(v, 4) for v in live.tcp_mm],
            "tcp_rpy_deg": None if live is None or live.tcp_rpy_deg is None
            else [round(v, 5) for v in live.tcp_rpy_deg],
            "tcp_frame": None if live is None else live.frame,
            "tcp_in_frame_mm": None if live is None else [round(v, 4) for v in live.frame_mm],
            "tcp_in_frame_rpy_deg": None if live is None or live.frame_rpy_deg is None
            else [round(v, 5) for v in live.frame_rpy_deg],
            "solutions": None if view is None else len(view.rows),
            "selected": None if target.selected is None else target.selected + 1,
            "moving": runner.moving,
            "motion": runner.running_label,
            "jog": {"mode": self.jog.mode.value, "frame": self.jog.frame.value},
            "guide": self.guide.state_dict(),
            "mode": runner.mode.value,
            "enabled": runner.enabled,
            "path": {"source": path.source, "waypoints": len(path.waypoints),
                     "state": path.state.value, "progress": round(path.progress(), 4),
                     "executed_parts": len(path.executed)},
            "program": self.program.state_dict(),
            "sensors": self.sensors.state_dict(),
            "log_tail": self.log.tail(10),
        }
