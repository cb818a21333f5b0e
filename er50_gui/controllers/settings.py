"""The motion settings the operator types: speed override, TCP speed, jog speeds and steps.

Validated as they are typed (:mod:`er50_gui.controllers.target_form`): the
marks always belong to the text on the screen, and a command that needs a
setting refuses while its field is marked.
"""

from __future__ import annotations

from dataclasses import dataclass

from er50_gui.controllers import target_form
from er50_gui.controllers.operator_log import Level, OperatorLog


@dataclass(frozen=True)
class Settings:
    speed_percent: float = 50.0  # override of the joint speeds and the TCP speed, 1..100 %
    tcp_speed_mm_s: float = 250.0  # MoveL and path speed
    jog_percent: float = 10.0  # continuous joint jog: % of each joint's maximum speed
    jog_linear_mm_s: float = 50.0  # continuous TCP jog along an axis
    jog_angular_deg_s: float = 10.0  # continuous TCP jog about an axis
    joint_step_deg: float = 5.0  # incremental jog steps
    linear_step_mm: float = 10.0
    angular_step_deg: float = 5.0


FieldSpec = target_form.FieldSpec
# The override scales every automatic motion (Move, Go to, replays and their approach,
# programs, regains): always in sight beside the operating mode.
OVERRIDE_FIELD = FieldSpec("speed_percent", "Override [%]", "%", 1.0, 100.0)
MOVE_FIELDS = (
    FieldSpec("tcp_speed_mm_s", "TCP speed [mm/s]", "mm/s", 1.0, 2000.0),
)
JOG_SPEED_FIELDS = (
    FieldSpec("jog_percent", "Joint jog [%]", "%", 1.0, 100.0),
    FieldSpec("jog_linear_mm_s", "Linear jog [mm/s]", "mm/s", 1.0, 250.0),
    FieldSpec("jog_angular_deg_s", "Angular jog [deg/s]", "deg/s", 1.0, 90.0),
)
JOG_STEP_FIELDS = (
    FieldSpec("joint_step_deg", "Joint step [deg]", "deg", 0.01, 90.0),
    FieldSpec("linear_step_mm", "Linear step [mm]", "mm", 0.01, 500.0),
    FieldSpec("angular_step_deg", "Angular step [deg]", "deg", 0.01, 90.0),
)
SETTING_FIELDS = (OVERRIDE_FIELD,) + MOVE_FIELDS + JOG_SPEED_FIELDS + JOG_STEP_FIELDS


class SettingsForm:
    def __init__(self, log: OperatorLog):
        self._log = log
        self.texts = {f.key: f"{getattr(Settings(), f.key):g}" for f in SETTING_FIELDS}
        self.revision = 0

    @property
    def errors(self) -> dict[str, str]:
        """The reason per marked field, for the texts as they are now."""
        return dict(target_form.check_form(SETTING_FIELDS, self.texts).errors)

    def set_text(self, key: str, text: str) -> None:
        if key not in self.texts:
            raise KeyError(key)
        if self.texts[key] != text:
            self.texts[key] = text
            self.revision += 1

    def settings(self, doing: str) -> Settings | None:
        """The settings, or None after telling the operator which fields stop ``doing``."""
        check = target_form.check_form(SETTING_FIELDS, self.texts)
        if not check.ok:
            self._log.say(Level.ERROR, target_form.refusal(doing, SETTING_FIELDS, check.errors))
            return None
        return Settings(**check.values)
