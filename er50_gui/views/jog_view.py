"""The jog panel: hold-to-jog buttons per joint and TCP axis, the mode, the frame, the speeds.

Draws only; :class:`~er50_gui.controllers.jog.JogController` decides. A
button press calls ``press`` and its release ``release``; so do the keys
(F1..F6: joint 1..6 plus, Shift: minus; with Ctrl: the TCP axes x, y, z,
roll, pitch, yaw), held as :class:`~er50_gui.views.held_keys.HeldKey` reads them (X's
auto-repeat filtered out: a held key is one jog).
"""

from __future__ import annotations

import tkinter as tk
from tkinter import ttk

from er50_gui.controllers.jog import Frame, JogAxis, JogMode
from er50_gui.controllers.jog_goals import jog_axes
from er50_gui.controllers.settings import JOG_SPEED_FIELDS, JOG_STEP_FIELDS
from er50_gui.views.held_keys import HeldKey
from er50_gui.views.widgets import FieldRow, Tooltip

JOG_KEYS = ("F1", "F2", "F3", "F4", "F5", "F6")
# Angular jogs turn about the jog frame's axes (base: the world's, through the TCP point).
AXIS_LABELS = {"x": "X", "y": "Y", "z": "Z", "roll": "Rx", "pitch": "Ry", "yaw": "Rz"}
AXIS_TIPS = {axis: (f"along the frame's {axis} axis" if axis in "xyz" else
                    f"turn about the frame's {label[1].lower()} axis through the TCP")
             for axis, label in AXIS_LABELS.items()}


class JogView:
    def __init__(self, parent, state):
        self.state = state
        self.tab = parent
        jog = state.jog
        top = ttk.Frame(parent)
        top.pack(fill="x")
        self.mode_var = tk.StringVar(value=jog.mode.value)
        self.mode_buttons = {}
        for mode, text in ((JogMode.CONTINUOUS, "hold to jog"), (JogMode.INCREMENTAL, "step")):
            button = ttk.Radiobutton(top, text=text, value=mode.value, variable=self.mode_var,
                                     command=lambda: jog.set_mode(JogMode(self.mode_var.get())))
            button.pack(side="left", padx=(0, 8))
            self.mode_buttons[mode] = button
        self.frame_var = tk.StringVar(value=jog.frame.value)
        for frame in Frame:
            ttk.Radiobutton(top, text=f"{frame.value} frame", value=frame.value,
                            variable=self.frame_var,
                            command=lambda: jog.set_frame(Frame(self.frame_var.get()))).pack(
                side="left", padx=(0, 8))
        fields = ttk.Frame(parent)
        fields.pack(fill="x", pady=(2, 0))
        self.setting_rows = {}
        settings = state.settings
        for column, group in enumerate((JOG_SPEED_FIELDS, JOG_STEP_FIELDS)):
            for row, field in enumerate(group):
                widget = FieldRow(fields, row, field.label, width=6, label_width=None,
                                  column=2 * column, reason_beside=False,
                                  on_change=lambda text, k=field.key: settings.set_text(k, text))
                widget.set_text(settings.texts[field.key])
                self.setting_rows[field.key] = widget
        self._buttons_frame = None
        self._keys = HeldKey(parent.winfo_toplevel(), self._key_axis, self._key_pressed,
                             lambda found: self.state.jog.release(*found))

    # ------------------------------------------------------------ building
    def robot_changed(self) -> None:
        """The new robot's joints and TCP axes, built beside the old ones and swapped in."""
        model = self.state.runner.model
        frame = ttk.Frame(self.tab)
        joints = ttk.LabelFrame(frame, text="Joints", padding=2)
        joints.grid(row=0, column=0, sticky="nw", padx=(0, 6))
        for j, name in enumerate(model.joint_names):
            label = ttk.Label(joints, text=name, width=9)
            label.grid(row=j, column=0, sticky="w")
            Tooltip(label, name)
            for column, sign in ((1, -1), (2, 1)):
                self._button(joints, j, column, JogAxis(joint=j), sign,
                             f"{'Shift+' if sign < 0 else ''}{JOG_KEYS[j]}" if j < 6 else "")
        tcp = ttk.LabelFrame(frame, text="TCP", padding=2)
        tcp.grid(row=0, column=1, sticky="nw")
        for i, axis in enumerate(jog_axes(model)):
            label = ttk.Label(tcp, text=AXIS_LABELS[axis], width=6)
            label.grid(row=i, column=0, sticky="w")
            Tooltip(label, AXIS_TIPS[axis])
            for column, sign in ((1, -1), (2, 1)):
                self._button(tcp, i, column, JogAxis(tcp=axis), sign,
                             f"Ctrl+{'Shift+' if sign < 0 else ''}{JOG_KEYS[i]}")
        frame.pack(fill="x", pady=(4, 0))
        if self._buttons_frame is not None:
            self._buttons_frame.destroy()
        self._buttons_frame = frame

    def _button(self, parent, row, column, axis: JogAxis, sign: int, key: str) -> None:
        button = ttk.Button(parent, text="-" if sign < 0 else "+", width=3)
        button.grid(row=row, column=column, padx=1, pady=1)
        button.bind("<ButtonPress-1>", lambda _e: self._press(axis, sign))
        button.bind("<ButtonRelease-1>", lambda _e: self.state.jog.release(axis, sign))
        Tooltip(button, f"Hold to jog (key {key})" if key else "Hold to jog")

    def _press(self, axis: JogAxis, sign: int) -> None:
        self.sync()  # the speeds and steps as the screen shows them
        self.state.jog.press(axis, sign)

    # ------------------------------------------------------------ keys
    def _key_axis(self, event):
        if event.keysym not in JOG_KEYS or self.state.runner.model is None:
            return None
        index = JOG_KEYS.index(event.keysym)
        shift, control = bool(event.state & 0x1), bool(event.state & 0x4)
        model = self.state.runner.model
        if control:
            axes = jog_axes(model)
            return None if index >= len(axes) else (JogAxis(tcp=axes[index]), -1 if shift else 1)
        return None if index >= model.n else (JogAxis(joint=index), -1 if shift else 1)

    def _key_pressed(self, found) -> None:
        self.sync()
        self.state.jog.press(*found)

    def focus_lost(self) -> None:
        """The window lost the keyboard: a held key's release would never arrive."""
        self._keys.focus_lost()

    # ------------------------------------------------------------ rendering
    def sync(self) -> None:
        for key, row in self.setting_rows.items():
            self.state.settings.set_text(key, row.entry.get())

    def render(self) -> None:
        errors = self.state.settings.errors
        for key, row in self.setting_rows.items():
            row.mark(errors.get(key, ""))
        self.mode_var.set(self.state.jog.mode.value)
        self.frame_var.set(self.state.jog.frame.value)
