"""The hand guiding panel in the Jog tab: the push, Guide (hold), the live TCP and wrench,
Record and Touch up (draws only; :class:`~er50_gui.controllers.guide.GuideController`
decides).

Guide is held as a jog button is: the press starts, the release ends (the arm
comes to rest); greyed out with the reason beside it outside T1 or without the
sim. The pose name box lists the robot's named poses: Record stores the pose
the arm holds under the name typed or chosen (replacing one asks), Touch up
replaces the chosen one (asks, saying how far it moves).
"""

from __future__ import annotations

import tkinter as tk
from tkinter import ttk

from er50_gui.controllers.guide import FORCE_FIELDS
from er50_gui.controllers.poses import Confirmation
from er50_gui.views import tk_dialogs
from er50_gui.views.widgets import SMALL_FONT, WARNING_COLOUR, FieldRow, Tooltip


class GuideView:
    def __init__(self, parent, state):
        self.state = state
        guide = state.guide
        self.frame = ttk.LabelFrame(parent, text="Hand guiding (T1, sim)", padding=2)
        self.frame.pack(fill="x", pady=(6, 0))
        fields = ttk.Frame(self.frame)
        fields.grid(row=0, column=0, columnspan=3, sticky="w")
        self.rows = {}
        for row, field in enumerate(FORCE_FIELDS):
            widget = FieldRow(fields, row, field.label, width=7, label_width=11,
                              on_change=lambda text, k=field.key: guide.set_text(k, text))
            widget.set_text(guide.texts[field.key])
            self.rows[field.key] = widget
        self.guide_button = ttk.Button(self.frame, text="Guide (hold)", width=14)
        self.guide_button.grid(row=1, column=0, sticky="w", pady=2)
        self.guide_button.bind("<ButtonPress-1>", lambda _e: self._press())
        self.guide_button.bind("<ButtonRelease-1>", lambda _e: guide.release())
        Tooltip(self.guide_button, "Hold: a simulated hand pushes the TCP with the push above "
                "(world frame); let go and the arm comes to rest")
        # Fixed sizes: the texts change while guiding, the controls around them stay put.
        self.reason = tk.Label(self.frame, text="", fg=WARNING_COLOUR, anchor="w",
                               justify="left", font=SMALL_FONT, wraplength=250, width=44,
                               height=3)
        self.reason.grid(row=1, column=1, columnspan=2, sticky="w", padx=(4, 0))
        self.live = ttk.Label(self.frame, text="", width=46, font=SMALL_FONT)
        self.live.grid(row=2, column=0, columnspan=3, sticky="w")
        self.wrench = ttk.Label(self.frame, text="", width=46, font=SMALL_FONT)
        self.wrench.grid(row=3, column=0, columnspan=3, sticky="w")
        poses = ttk.Frame(self.frame)
        poses.grid(row=4, column=0, columnspan=3, sticky="w", pady=2)
        self.pose_name = ttk.Combobox(poses, width=14, postcommand=self._list_poses)
        self.pose_name.pack(side="left")
        Tooltip(self.pose_name, "The named pose Record stores to or Touch up replaces")
        self.record_button = ttk.Button(poses, text="Record", width=8, command=self._record)
        self.record_button.pack(side="left", padx=2)
        self.touch_up_button = ttk.Button(poses, text="Touch up...", width=11,
                                          command=self._touch_up)
        self.touch_up_button.pack(side="left", padx=2)
        self._rendered = None

    def ask(self, confirmation: Confirmation) -> bool:
        """Put the question; True when the operator said yes (and it was done)."""
        if not tk_dialogs.ask_yes_no(self.frame, "Hand guiding", confirmation.question):
            return False
        return confirmation.confirm()

    def _press(self) -> None:
        if self.guide_button.instate(["disabled"]):
            return  # greyed out: the reason is shown beside it
        self.sync()
        self.state.guide.press()

    def focus_lost(self) -> None:
        """The window lost the pointer's button: its release would never arrive."""
        self.state.guide.release()

    def _list_poses(self) -> None:
        self.pose_name.configure(values=self.state.poses.names())

    def _record(self) -> None:
        result = self.state.guide.record(self.pose_name.get())
        if isinstance(result, Confirmation):
            self.ask(result)

    def _touch_up(self) -> None:
        result = self.state.guide.touch_up(self.pose_name.get())
        if isinstance(result, Confirmation):
            self.ask(result)

    def sync(self) -> None:
        for key, row in self.rows.items():
            self.state.guide.set_text(key, row.entry.get())

    def render(self) -> None:
        guide, runner = self.state.guide, self.state.runner
        key = (guide.revision, runner.mode, runner.output_name, id(runner.output),
               id(runner.model))
        if key == self._rendered:
            return  # nothing it shows has changed
        self._rendered = key
        errors = guide.errors
        for key, row in self.rows.items():
            row.mark(errors.get(key, ""))
        reason = guide.unavailable()
        self.guide_button.state(["disabled"] if reason is not None else ["!disabled"])
        self.reason.configure(text="" if reason is None else f"{reason[0].upper()}{reason[1:]}.")
        reading = guide.reading
        if reading is None:
            self.live.configure(text="TCP: not guided yet")
            self.wrench.configure(text="Force/torque at the flange: -")
            return
        x, y, z = reading.tcp_mm
        self.live.configure(text=f"TCP {x:8.1f} {y:8.1f} {z:8.1f} mm  {reading.speed_mm_s:5.0f} "
                            f"mm/s{'' if reading.pushed else '  (let go)'}")
        fx, fy, fz = reading.force_n
        tx, ty, tz = reading.torque_nm
        self.wrench.configure(text=f"F {fx:6.1f} {fy:6.1f} {fz:6.1f} N   "
                              f"T {tx:5.1f} {ty:5.1f} {tz:5.1f} N m (flange)")
