"""Hand guiding from the window: a simulated hand pushes the TCP while Guide is held.

No tkinter here. The operator types the hand's push (X, Y, Z [N], world frame)
and holds *Guide*: the sim output runs hand guiding in its own process
(:meth:`outputs.process_output.ProcessOutput.guide`, the loop the CLI's
``guide`` runs: the flange's force/torque sensor read, the admittance law, the
safety gate), the hand pushing while the control is held. Releasing it lets the
hand go and the arm comes to rest by the admittance law (a controlled stop:
from T1's 250 mm/s within 15 mm); STOP lets go too and reports a stop. Only in
T1, only on the sim output, only for an arm: otherwise the control is greyed
out with the reason (:meth:`GuideController.unavailable`). Held, Guide is watched by
the deadman (:mod:`.deadman`): its beats go to the output's child, which lets the hand
go once they stop, as if Guide had been released.

*Record* stores the pose the arm holds as a named pose (the store ``guide
--save`` writes; replacing one asks first); *Touch up* replaces the chosen
named pose by it, once the operator has said yes to a question saying how far
the pose moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from er50_gui.controllers import target_form
from er50_gui.controllers.motion_runner import MotionRunner, MotionStatus
from er50_gui.controllers.operator_log import Level, OperatorLog
from er50_gui.controllers.poses import Confirmation
from motion.admittance import AdmittanceParams, t1_only_refusal
from outputs.hand_guiding import MAX_HAND_FORCE_N
from units import m_to_mm

GUIDE_OUTPUT = "sim"  # the output with a flange force/torque sensor and a hand
FORCE_FIELDS = tuple(target_form.FieldSpec(f"f{axis}", f"Push {axis.upper()} [N]", "N",
                                            -MAX_HAND_FORCE_N, MAX_HAND_FORCE_N)
                      for axis in "xyz")
LABEL = "hand guiding"
GUIDE_HOLD = "Guide"  # its name in the deadman's words


@dataclass(frozen=True)
class GuideReading:
    """The latest guided sample, as the panel shows it."""

    tcp_mm: tuple[float, float, float]  # the TCP in the world [mm]
    speed_mm_s: float
    force_n: tuple[float, float, float]  # the flange sensor's force, flange frame [N]
    torque_nm: tuple[float, float, float]  # its torque about the flange's origin [N m]
    pushed: bool  # the hand pushed during this sample


class GuideController:
    def __init__(self, log: OperatorLog, runner: MotionRunner, poses):
        self.log = log
        self.runner = runner
        self._poses = poses  # () -> PosesController (read when first needed)
        self.texts = {"fx": "0", "fy": "100", "fz": "0"}
        self.reading: GuideReading | None = None
        self.let_go: GuideReading | None = None  # the first sample after the hand let go
        self.guiding = False  # Guide is held (the hand pushes)
        self.revision = 0
        self._output = None  # the output this guiding runs on (hold_hand goes to it)

    # ------------------------------------------------------------ the form
    @property
    def errors(self) -> dict[str, str]:
        check = target_form.check_form(FORCE_FIELDS, self.texts)
        errors = dict(check.errors)
        if check.ok:
            magnitude = float(np.linalg.norm([check.values[f.key] for f in FORCE_FIELDS]))
            deadband = AdmittanceParams().deadband_n
            reason = None
            if magnitude <= deadband:
                reason = (f"the push is {magnitude:g} N: more than the {deadband:g} N "
                          "deadband moves the arm")
            elif magnitude > MAX_HAND_FORCE_N:
                reason = (f"the push is {magnitude:.0f} N: hand guiding allows up to "
                          f"{MAX_HAND_FORCE_N:g} N")
            if reason is not None:
                errors = {f.key: reason for f in FORCE_FIELDS}
        return errors

    def set_text(self, key: str, text: str) -> None:
        if key not in self.texts:
            raise KeyError(key)
        if self.texts[key] != text:
            self.texts[key] = text
            self.revision += 1

    def force_n(self) -> np.ndarray | None:
        """The push typed [N], or None after telling the operator which fields are marked."""
        errors = self.errors
        if errors:
            self.log.say(Level.ERROR, target_form.refusal("guided", FORCE_FIELDS, errors))
            return None
        values = target_form.check_form(FORCE_FIELDS, self.texts).values
        return np.array([values[f.key] for f in FORCE_FIELDS])

    # ------------------------------------------------------------ guiding
    def unavailable(self) -> str | None:
        """Why Guide cannot be used now (None: it can), the greyed control's reason."""
        runner = self.runner
        if runner.model is None:
            return "the robot is still loading"
        if runner.model.position_only:
            return f"hand guiding guides an arm's TCP; {runner.model.name} is a leg"
        if runner.output_name != GUIDE_OUTPUT:
            return (f"hand guiding needs the {GUIDE_OUTPUT} output's force/torque sensor; "
                    f"the output is {runner.output_name}")
        if not hasattr(runner.output, "guide"):  # a sim not in its own process
            return f"hand guiding needs a force/torque sensor; this {GUIDE_OUTPUT} has none"
        refusal = t1_only_refusal(runner.mode)
        if refusal is not None:
            return f"{refusal}: choose T1"
        return None

    def press(self) -> bool:
        """Guide went down: the hand pushes from now until :meth:`release`."""
        if self.guiding and self.runner.moving:
            return True  # a key's repeat: still held
        reason = self.unavailable()
        if reason is not None:
            self.log.say(Level.ERROR, f"Not guided: {reason[0].upper()}{reason[1:]}.")
            return False
        force = self.force_n()
        if force is None:
            return False
        output, mode, deadman = self.runner.output, self.runner.mode, self.runner.deadman
        output.hold_hand(True)  # before the work starts: a quick release is never lost
        deadman.hold(GUIDE_HOLD, self.release, on_beat=output.beat)  # the child's first beat
        started = self.runner.run_steered(
            f"{LABEL} ({', '.join(f'{v:g}' for v in force)}) N",
            self._work(mode, force, deadman.timeout_s if deadman.armed else None),
            self._take_reading, self._finished)
        if not started:
            output.hold_hand(False)
            deadman.let_go(GUIDE_HOLD)
            return False
        self._output, self.guiding, self.reading, self.let_go = output, True, None, None
        self.revision += 1
        return True

    def release(self) -> None:
        """Guide came up: the hand lets go; the arm comes to rest by the admittance law."""
        if self._output is not None:
            self._output.hold_hand(False)
        self.runner.deadman.let_go(GUIDE_HOLD)
        if self.guiding:
            self.guiding = False
            self.revision += 1

    def stop(self) -> None:
        """STOP (the runner stops the output, which ends the push): the hand lets go."""
        self.release()

    def robot_changed(self, _model) -> None:
        self.release()
        self.reading = None

    def _work(self, mode, force, deadman_s):
        def work(output, token, report):
            def on_sample(sample, wrench):
                report(sample.q, GuideReading(
                    tuple(float(v) for v in m_to_mm(sample.tcp_m)),
                    float(m_to_mm(sample.speed_m_s)),
                    tuple(float(v) for v in wrench.force_n),
                    tuple(float(v) for v in wrench.torque_nm), sample.pushed))

            result = output.guide(mode, force, on_sample=on_sample, token=token,
                                  deadman_s=deadman_s)
            status = MotionStatus.COMPLETED if result.ok else MotionStatus.FAILED
            return status, result.message
        return work

    def _take_reading(self, reading: GuideReading) -> None:
        self.reading = reading
        if not reading.pushed and self.let_go is None:
            self.let_go = reading
        self.revision += 1

    def _finished(self, _outcome) -> None:
        self.release()
        self._output = None

    # ------------------------------------------------------------ record, touch up
    def record(self, name: str) -> bool | Confirmation:
        """Store the pose the arm holds as the named pose ``name`` (replacing one asks)."""
        return self._poses().save(name)

    def touch_up(self, name: str) -> bool | Confirmation:
        """A Confirmation whose ``confirm()`` replaces the named pose ``name`` by the pose the
        arm holds; the question says how far the pose moves."""
        return self._poses().touch_up(name)

    def state_dict(self) -> dict:
        reading = self.reading
        return {"guiding": self.guiding, "unavailable": self.unavailable(),
                "force_fields": dict(self.texts),
                "reading": None if reading is None else {
                    "tcp_mm": [round(v, 4) for v in reading.tcp_mm],
                    "speed_mm_s": round(reading.speed_mm_s, 3),
                    "force_n": [round(v, 3) for v in reading.force_n],
                    "torque_nm": [round(v, 4) for v in reading.torque_nm],
                    "pushed": reading.pushed}}
