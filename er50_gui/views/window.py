"""The operator's window: Tk widgets that forward events to the controllers and render them.

No logic lives here. A 30 Hz ``after()`` tick calls the controllers' ``poll``
and re-renders what changed; the 3D view redraws through ``draw_idle`` only
when the robot or what it shows changed, so it never queues more frames than
the screen can take. Keyboard: Enter or Alt+S solves, Alt+M moves, Alt+U uses
the current pose, Escape stops. The Kinematics tab shows the chosen robot's
Jacobian, its singular conditions and a manipulability slice with the current
configuration marked (:mod:`er50_gui.kinematics_controller` derives them).
"""

from __future__ import annotations

import logging
import time
import tkinter as tk
from pathlib import Path
from tkinter import filedialog, ttk

import numpy as np
from matplotlib.backends.backend_tkagg import FigureCanvasTkAgg
from matplotlib.figure import Figure

from er50_gui.kinematics_controller import KinematicsController, KinematicsState, LineStyle
from er50_gui.operator_controller import SETTING_FIELDS, Activity, Frame, Level, MoveMode
from er50_gui.path_controller import PathController, ReplayState
from er50_gui.poses_controller import PosesController
from er50_gui.scene_artist import SceneArtist
from motion.trajectory_plot import draw_trajectory

log = logging.getLogger(__name__)

TITLE = "ER50 Controller"
TICK_MS = 25  # 40 Hz: poll the controllers, render, request a 3D frame
STATE_EVERY_S = 0.25  # --state-file refresh period
ERROR_COLOUR = "#b00020"
WARNING_COLOUR = "#a05a00"
BAR_WIDTH = 150
KINEMATICS_TAB = 2  # index in the views notebook: 3D view, Plots, Kinematics
UNREACHABLE_COLOUR = "#d9d9d9"  # slice points without an in-limit configuration
TEXT_STYLES = {  # tag options of the Kinematics text, by LineStyle
    LineStyle.HEADING: {"font": ("TkDefaultFont", 9, "bold"), "spacing1": 6},
    LineStyle.BODY: {},
    LineStyle.FORMULA: {"font": ("TkFixedFont", 9), "lmargin2": 24},
    LineStyle.DETAIL: {"font": ("TkFixedFont", 8), "lmargin1": 12, "lmargin2": 24},
    LineStyle.MEANING: {"foreground": "#1b5e20", "lmargin1": 12, "lmargin2": 12},
    LineStyle.NOTE: {"foreground": "#616161"},
}


class OperatorWindow:
    def __init__(self, root: tk.Tk, operator, poses_file, robot_choices, output_names,
                 state_file=None, started_s: float | None = None,
                 kinematics: KinematicsController | None = None):
        self.root = root
        self.operator = operator
        self.paths = PathController(operator)
        self.kinematics = kinematics if kinematics is not None else KinematicsController(operator)
        self.poses = None
        self._poses_file = poses_file
        self._state_file = state_file
        self._started_s = started_s if started_s is not None else time.perf_counter()
        self.shown_after_s: float | None = None  # first tick of the event loop
        self.usable_after_s: float | None = None  # robot loaded, form filled
        self._after_id = None
        self._closing = False
        self._model = None
        self._rendered = {}
        self._last_state_write = 0.0
        self._scene_key = None
        root.title(f"{TITLE}: loading")
        root.geometry("1270x790+0+0")
        root.minsize(1100, 700)
        style = ttk.Style(root)
        style.theme_use("clam")
        style.configure("Treeview", font=("TkDefaultFont", 9))
        self._build(robot_choices, output_names)
        root.protocol("WM_DELETE_WINDOW", self.close)
        root.report_callback_exception = self._callback_failed
        root.bind_all("<Escape>", lambda _e: self._stop())
        root.bind_all("<Alt-s>", lambda _e: self._solve())
        root.bind_all("<Alt-m>", lambda _e: self._move())
        root.bind_all("<Alt-u>", lambda _e: self._use_current())
        self._after_id = root.after(TICK_MS, self._tick)

    # ================================================================ building
    def _build(self, robot_choices, output_names) -> None:
        root = self.root
        root.columnconfigure(1, weight=1)
        root.rowconfigure(1, weight=1)
        self._build_top(robot_choices, output_names)
        left = ttk.Frame(root, padding=4)
        left.grid(row=1, column=0, sticky="nsew")
        right = ttk.Frame(root, padding=4)
        right.grid(row=1, column=1, sticky="nsew")
        right.columnconfigure(0, weight=1)
        right.rowconfigure(1, weight=1)
        self._build_target(left)
        self._build_move(left)
        self._build_tools(left)
        self._build_solutions(right)
        middle = ttk.Frame(right)
        middle.grid(row=1, column=0, sticky="nsew")
        middle.columnconfigure(0, weight=1)
        middle.rowconfigure(0, weight=1)
        self._build_views(middle)
        self._build_live(middle)
        self._build_bottom()

    def _build_top(self, robot_choices, output_names) -> None:
        bar = ttk.Frame(self.root, padding=(6, 4))
        bar.grid(row=0, column=0, columnspan=2, sticky="ew")
        ttk.Label(bar, text="Robot:").pack(side="left")
        self.robot_var = tk.StringVar(value=self.operator.robot_choice)
        robots = ttk.Combobox(bar, textvariable=self.robot_var, values=list(robot_choices),
                              width=10, state="readonly")
        robots.pack(side="left", padx=(2, 4))
        robots.bind("<<ComboboxSelected>>", lambda _e: self._choose_robot(self.robot_var.get()))
        ttk.Button(bar, text="Open robot YAML...", command=self._open_robot_file).pack(
            side="left", padx=(0, 16))
        ttk.Label(bar, text="Output:").pack(side="left")
        self.output_var = tk.StringVar(value=self.operator.output_name)
        outputs = ttk.Combobox(bar, textvariable=self.output_var, values=list(output_names),
                               width=6, state="readonly")
        outputs.pack(side="left", padx=(2, 8))
        outputs.bind("<<ComboboxSelected>>",
                     lambda _e: self.operator.choose_output(self.output_var.get()))
        self.output_label = ttk.Label(bar, text="", width=60)
        self.output_label.pack(side="left")
        self.activity_label = ttk.Label(bar, text="", font=("TkDefaultFont", 10, "bold"))
        self.activity_label.pack(side="right")

    def _build_target(self, parent) -> None:
        box = ttk.LabelFrame(parent, text="Target (TCP in the base frame)", padding=4)
        box.pack(fill="x")
        self.entries, self.entry_errors, self.entry_rows = {}, {}, {}
        labels = {"x": "X [mm]", "y": "Y [mm]", "z": "Z [mm]", "roll": "Roll [deg]",
                  "pitch": "Pitch [deg]", "yaw": "Yaw [deg]"}
        for row, (key, label) in enumerate(labels.items()):
            widgets = (ttk.Label(box, text=label, width=11),
                       ttk.Entry(box, width=12),
                       tk.Label(box, text="", fg=ERROR_COLOUR, anchor="w", width=30,
                                font=("TkDefaultFont", 8)))
            for column, widget in enumerate(widgets):
                widget.grid(row=row, column=column, sticky="w", padx=2, pady=1)
            entry = widgets[1]
            entry.bind("<KeyRelease>", lambda _e, k=key: self._typed(k))
            entry.bind("<Return>", lambda _e: self._solve())
            self.entries[key], self.entry_errors[key] = entry, widgets[2]
            self.entry_rows[key] = widgets
        buttons = ttk.Frame(box)
        buttons.grid(row=6, column=0, columnspan=3, sticky="w", pady=(4, 0))
        ttk.Button(buttons, text="Use current pose", underline=0,
                   command=self._use_current).pack(side="left")
        self.solve_button = ttk.Button(buttons, text="Solve", underline=0, command=self._solve)
        self.solve_button.pack(side="left", padx=6)

    def _build_move(self, parent) -> None:
        box = ttk.LabelFrame(parent, text="Move", padding=4)
        box.pack(fill="x", pady=(6, 0))
        self.mode_var = tk.StringVar(value=MoveMode.MOVEJ.value)
        for mode in MoveMode:
            ttk.Radiobutton(box, text=mode.value, value=mode.value, variable=self.mode_var,
                            command=lambda: self.operator.set_mode(MoveMode(self.mode_var.get()))
                            ).grid(row=0, column=mode is MoveMode.MOVEL, sticky="w")
        self.setting_entries, self.setting_errors = {}, {}
        for row, field in enumerate(SETTING_FIELDS[:2], start=1):
            self._setting_row(box, row, field)
        buttons = ttk.Frame(box)
        buttons.grid(row=3, column=0, columnspan=3, sticky="w", pady=(4, 0))
        self.move_button = ttk.Button(buttons, text="Move", underline=0, command=self._move)
        self.move_button.pack(side="left")
        tk.Button(buttons, text="STOP (Esc)", bg="#c62828", fg="white", activebackground="#e53935",
                  font=("TkDefaultFont", 11, "bold"), width=12, command=self._stop).pack(
            side="left", padx=10)

    def _setting_row(self, parent, row, field) -> None:
        ttk.Label(parent, text=field.label, width=17).grid(row=row, column=0, sticky="w")
        entry = ttk.Entry(parent, width=8)
        entry.insert(0, self.operator.setting_texts[field.key])
        entry.grid(row=row, column=1, sticky="w", padx=2, pady=1)
        entry.bind("<KeyRelease>", lambda _e, k=field.key, w=entry:
                   self.operator.set_text(k, w.get()))
        error = tk.Label(parent, text="", fg=ERROR_COLOUR, font=("TkDefaultFont", 8))
        error.grid(row=row, column=2, sticky="w")
        self.setting_entries[field.key], self.setting_errors[field.key] = entry, error

    def _build_tools(self, parent) -> None:
        tabs = ttk.Notebook(parent)
        tabs.pack(fill="both", expand=True, pady=(6, 0))
        self.jog_tab = ttk.Frame(tabs, padding=4)
        poses_tab = ttk.Frame(tabs, padding=4)
        path_tab = ttk.Frame(tabs, padding=4)
        tabs.add(self.jog_tab, text="Jog")
        tabs.add(poses_tab, text="Named poses")
        tabs.add(path_tab, text="Path")
        # The pose file is read when the operator looks at the poses, not at start-up.
        self.tools_tabs = tabs
        tabs.bind("<<NotebookTabChanged>>", lambda _e: self._poses_tab_shown())
        self._build_poses(poses_tab)
        self._build_path(path_tab)

    def _build_jog(self) -> None:
        """Rebuilt for each robot: one row per joint, TCP axes by robot kind."""
        tab = self.jog_tab
        for child in tab.winfo_children():
            child.destroy()
        model = self.operator.model
        steps = ttk.Frame(tab)
        steps.grid(row=0, column=0, columnspan=2, sticky="w")
        for row, field in enumerate(SETTING_FIELDS[2:]):
            self._setting_row(steps, row, field)
        joints = ttk.LabelFrame(tab, text="Joints", padding=2)
        joints.grid(row=1, column=0, sticky="nw", padx=(0, 6))
        rows = (model.n + 1) // 2
        for j in range(model.n):
            row, column = j % rows, (j // rows) * 3
            ttk.Label(joints, text=f"J{j + 1}", width=3).grid(row=row, column=column, sticky="w")
            for offset, sign in ((1, -1), (2, 1)):
                ttk.Button(joints, text="-" if sign < 0 else "+", width=2,
                           command=lambda j=j, s=sign: self.operator.jog_joint(j, s)).grid(
                    row=row, column=column + offset)
        tcp = ttk.LabelFrame(tab, text="TCP", padding=2)
        tcp.grid(row=1, column=1, sticky="nw")
        self.frame_var = tk.StringVar(value=self.operator.jog_frame.value)
        for column, frame in enumerate(Frame):
            ttk.Radiobutton(tcp, text=f"{frame.value} frame", value=frame.value,
                            variable=self.frame_var, command=lambda: self.operator.set_jog_frame(
                                Frame(self.frame_var.get()))).grid(row=0, column=column * 2,
                                                                   columnspan=2, sticky="w")
        axes = ["x", "y", "z"] + ([] if model.position_only else ["roll", "pitch", "yaw"])
        for i, axis in enumerate(axes):
            row, column = 1 + i % 3, (i // 3) * 2
            cell = ttk.Frame(tcp)
            cell.grid(row=row, column=column, columnspan=2, sticky="w", padx=2)
            ttk.Label(cell, text=axis.upper() if len(axis) == 1 else axis, width=5).pack(
                side="left")
            for sign in (-1, 1):
                ttk.Button(cell, text="-" if sign < 0 else "+", width=2,
                           command=lambda a=axis, s=sign: self.operator.jog_tcp(a, s)).pack(
                    side="left")

    def _build_poses(self, tab) -> None:
        self.pose_list = tk.Listbox(tab, height=7, exportselection=False)
        self.pose_list.grid(row=0, column=0, rowspan=5, sticky="nsew")
        tab.columnconfigure(0, weight=1)
        self.pose_name = ttk.Entry(tab, width=18)
        self.pose_name.grid(row=0, column=1, sticky="ew", padx=4)
        actions = (("Save current as name", self._save_pose), ("Go to", self._go_to_pose),
                   ("Rename to name", self._rename_pose), ("Delete", self._delete_pose))
        for row, (text, command) in enumerate(actions, start=1):
            ttk.Button(tab, text=text, command=command).grid(row=row, column=1, sticky="ew",
                                                            padx=4, pady=1)

    def _build_path(self, tab) -> None:
        row = ttk.Frame(tab)
        row.pack(fill="x")
        ttk.Button(row, text="Open CSV...", command=self._open_path).pack(side="left")
        ttk.Button(row, text="Check", command=self.paths.check).pack(side="left", padx=2)
        ttk.Button(row, text="Export...", command=self._export_path).pack(side="left", padx=2)
        row = ttk.Frame(tab)
        row.pack(fill="x", pady=2)
        for text, command in (("Replay", self.paths.replay), ("Pause", self.paths.pause),
                              ("Resume", self.paths.resume), ("Stop", self.paths.stop)):
            ttk.Button(row, text=text, command=command, width=7).pack(side="left", padx=1)
        self.path_progress = ttk.Progressbar(tab, maximum=1.0, length=300)
        self.path_progress.pack(fill="x", pady=2)
        self.path_label = ttk.Label(tab, text="No path loaded.", wraplength=380)
        self.path_label.pack(fill="x")
        self.step_box = ttk.LabelFrame(tab, text="Step generator (leg)", padding=2)
        self.step_entries = {}
        for column, (key, label, default) in enumerate((("length", "length [mm]", "100"),
                                                        ("height", "height [mm]", "50"),
                                                        ("duration", "time [s]", "1"))):
            ttk.Label(self.step_box, text=label).grid(row=0, column=column)
            entry = ttk.Entry(self.step_box, width=7)
            entry.insert(0, default)
            entry.grid(row=1, column=column, padx=2)
            self.step_entries[key] = entry
        ttk.Button(self.step_box, text="Generate", command=self._generate_step).grid(
            row=1, column=3, padx=2)

    def _build_solutions(self, parent) -> None:
        box = ttk.LabelFrame(parent, text="IK solutions: joints [deg], the nearest valid one "
                             "selected", padding=4)
        box.grid(row=0, column=0, sticky="ew")
        box.columnconfigure(0, weight=1)
        self.table = ttk.Treeview(box, height=6, show="headings", selectmode="browse")
        self.table.grid(row=0, column=0, sticky="ew")
        scroll = ttk.Scrollbar(box, orient="vertical", command=self.table.yview)
        scroll.grid(row=0, column=1, sticky="ns")
        self.table.configure(yscrollcommand=scroll.set)
        self.table.tag_configure("blocked", foreground="#888888")
        self.table.bind("<<TreeviewSelect>>", self._table_selected)
        # Fixed heights: a longer message must not resize the 3D view (a full redraw).
        self.solve_label = tk.Label(box, text="Type a target and press Solve.", anchor="nw",
                                    justify="left", wraplength=760, height=2)
        self.solve_label.grid(row=1, column=0, columnspan=2, sticky="ew")
        self.selection_label = tk.Label(box, text="", anchor="nw", justify="left",
                                        wraplength=760, height=2)
        self.selection_label.grid(row=2, column=0, columnspan=2, sticky="ew")

    def _build_views(self, parent) -> None:
        tabs = ttk.Notebook(parent)
        tabs.grid(row=0, column=0, sticky="nsew")
        self.view_tabs = tabs
        view = ttk.Frame(tabs)
        plots = ttk.Frame(tabs)
        kinematics = ttk.Frame(tabs, padding=2)
        tabs.add(view, text="3D view")
        tabs.add(plots, text="Plots")
        tabs.add(kinematics, text="Kinematics")
        self.figure = Figure(figsize=(5.4, 4.2), dpi=80)
        self.figure.subplots_adjust(left=0, right=1, top=1, bottom=0)
        self.canvas = FigureCanvasTkAgg(self.figure, master=view)
        self.canvas.get_tk_widget().pack(fill="both", expand=True)
        self.scene = SceneArtist(self.figure)
        self.scene.attach(self.canvas)
        self.plot_figure = Figure(figsize=(5.4, 4.2), dpi=80)
        self.plot_canvas = FigureCanvasTkAgg(self.plot_figure, master=plots)
        self.plot_canvas.get_tk_widget().pack(fill="both", expand=True)
        tabs.bind("<<NotebookTabChanged>>", lambda _e: self._view_tab_changed())
        self._plotted = None
        self._build_kinematics(kinematics)

    def _build_kinematics(self, tab) -> None:
        bar = ttk.Frame(tab)
        bar.pack(side="bottom", fill="x", pady=(2, 0))
        self.kinematics_button = ttk.Button(bar, text="Recompute slice",
                                            command=self._refresh_kinematics)
        self.kinematics_button.pack(side="right")
        # A fixed height: a longer message must not resize the views above.
        self.kinematics_label = tk.Label(bar, text="", anchor="w", justify="left",
                                         wraplength=330, height=3, font=("TkDefaultFont", 8))
        self.kinematics_label.pack(side="left", fill="x", expand=True)
        panes = ttk.PanedWindow(tab, orient="horizontal")
        panes.pack(fill="both", expand=True)
        text_box = ttk.Frame(panes)
        self.kinematics_text = tk.Text(text_box, width=26, wrap="word", state="disabled",
                                       font=("TkDefaultFont", 8), padx=3)
        scroll = ttk.Scrollbar(text_box, orient="vertical", command=self.kinematics_text.yview)
        self.kinematics_text.configure(yscrollcommand=scroll.set)
        scroll.pack(side="right", fill="y")
        self.kinematics_text.pack(side="left", fill="both", expand=True)
        for style, options in TEXT_STYLES.items():
            self.kinematics_text.tag_configure(style.value, **options)
        plot_box = ttk.Frame(panes)
        self.slice_figure = Figure(figsize=(3.2, 3.0), dpi=80, layout="constrained")
        self.slice_canvas = FigureCanvasTkAgg(self.slice_figure, master=plot_box)
        self.slice_canvas.get_tk_widget().pack(fill="both", expand=True)
        panes.add(text_box, weight=2)
        panes.add(plot_box, weight=3)
        self._slice_drawn = None  # the SliceView on the figure
        self._marker_drawn = None  # the Marker on the figure
        self._marker_artist = self._marker_text = None

    def _build_live(self, parent) -> None:
        box = ttk.LabelFrame(parent, text="Live state", padding=4)
        box.grid(row=0, column=1, sticky="nsew", padx=(6, 0))
        self.live_box = box
        self.bars = []
        self.tcp_label = ttk.Label(box, text="", justify="left", font=("TkFixedFont", 9))
        self.tracking_label = ttk.Label(box, text="")
        self.fps_label = ttk.Label(box, text="")
        self.motion_progress = ttk.Progressbar(box, maximum=1.0, length=BAR_WIDTH + 110)

    def _build_live_bars(self) -> None:
        box = self.live_box
        for child in box.winfo_children():
            child.grid_forget()
        self.bars = []
        model = self.operator.model
        for j, name in enumerate(model.joint_names):
            ttk.Label(box, text=name).grid(row=2 * j, column=0, sticky="w")
            value = ttk.Label(box, text="", font=("TkFixedFont", 9))
            value.grid(row=2 * j, column=1, sticky="e")
            bar = tk.Canvas(box, width=BAR_WIDTH + 100, height=12, highlightthickness=0)
            bar.grid(row=2 * j + 1, column=0, columnspan=2, sticky="w")
            bar.create_rectangle(0, 2, BAR_WIDTH + 100, 10, fill="#e0e0e0", outline="#909090")
            marker = bar.create_rectangle(0, 0, 4, 12, fill="#1565c0", outline="")
            self.bars.append((value, bar, marker))
        row = 2 * model.n
        self.tcp_label.grid(row=row, column=0, columnspan=2, sticky="w", pady=(6, 0))
        self.tracking_label.grid(row=row + 1, column=0, columnspan=2, sticky="w")
        ttk.Label(box, text="motion").grid(row=row + 2, column=0, sticky="w")
        self.motion_progress.grid(row=row + 3, column=0, columnspan=2, sticky="w")
        self.fps_label.grid(row=row + 4, column=0, columnspan=2, sticky="w")

    def _build_bottom(self) -> None:
        bottom = ttk.Frame(self.root, padding=(4, 0, 4, 4))
        bottom.grid(row=2, column=0, columnspan=2, sticky="ew")
        bottom.columnconfigure(0, weight=1)
        self.status_label = tk.Label(bottom, text="", anchor="w", relief="sunken",
                                     font=("TkDefaultFont", 10, "bold"))
        self.status_label.grid(row=0, column=0, columnspan=2, sticky="ew")
        self.log_text = tk.Text(bottom, height=4, wrap="word", state="disabled",
                                font=("TkDefaultFont", 9))
        self.log_text.grid(row=1, column=0, sticky="ew")
        self.log_text.tag_configure("error", foreground=ERROR_COLOUR)
        self.log_text.tag_configure("warning", foreground=WARNING_COLOUR)
        scroll = ttk.Scrollbar(bottom, orient="vertical", command=self.log_text.yview)
        scroll.grid(row=1, column=1, sticky="ns")
        self.log_text.configure(yscrollcommand=scroll.set)
        self._logged = 0
        self._log_origin = self.operator.started_s

    # ================================================================ events
    def _typed(self, key) -> None:
        self.operator.set_text(key, self.entries[key].get())

    def _sync_entries(self) -> None:
        """Every field's text goes to the controller (typing, pasting, xdotool)."""
        for key, entry in self.entries.items():
            if self.operator.texts.get(key) != entry.get():
                self.operator.set_text(key, entry.get())
        for key, entry in self.setting_entries.items():
            if entry.winfo_exists() and self.operator.setting_texts.get(key) != entry.get():
                self.operator.set_text(key, entry.get())

    def _solve(self) -> None:
        self._sync_entries()
        self.operator.solve()
        self._render()  # show the table now, not at the next tick

    def _move(self) -> None:
        self._sync_entries()
        self.operator.move()
        self._render()

    def _stop(self) -> None:
        if self.paths.state is ReplayState.IDLE:
            self.operator.stop()
        else:
            self.paths.stop()
        self._render()

    def _use_current(self) -> None:
        if self.operator.use_current_pose():
            self._fill_entries()

    def _table_selected(self, _event) -> None:
        chosen = self.table.selection()
        if chosen and self.operator.selected != int(chosen[0]):
            self.operator.select(int(chosen[0]))

    def _choose_robot(self, choice: str) -> None:
        if not self.operator.choose_robot(choice):
            self.robot_var.set(self.operator.robot_choice)

    def _open_robot_file(self) -> None:
        path = filedialog.askopenfilename(title="Robot file", filetypes=[("Robot YAML", "*.yaml"),
                                                                          ("All files", "*")])
        if path:
            self._choose_robot(path)

    def _open_path(self) -> None:
        path = filedialog.askopenfilename(title="Path file", filetypes=[("Path CSV", "*.csv"),
                                                                         ("All files", "*")])
        if path:
            self.paths.open_csv(path)

    def _export_path(self) -> None:
        path = filedialog.asksaveasfilename(title="Export trajectory (CSV; the plot beside it)",
                                            defaultextension=".csv",
                                            filetypes=[("Trajectory CSV", "*.csv")])
        if path:
            self.paths.export(path, Path(path).with_suffix(".png"))

    def _generate_step(self) -> None:
        from er50_gui.target_form import FieldSpec, parse_number

        values = []
        for key, unit, low, high in (("length", "mm", 0.0, 1000.0), ("height", "mm", 0.0, 500.0),
                                     ("duration", "s", 0.05, 60.0)):
            value, reason = parse_number(FieldSpec(key, key, unit, low, high),
                                         self.step_entries[key].get())
            if reason is not None:
                self.operator.say(Level.ERROR, f"Step {key}: {reason}; nothing generated.")
                return
            values.append(value)
        self.paths.generate_steps(*values)

    def _pose_choice(self) -> str | None:
        chosen = self.pose_list.curselection()
        if not chosen:
            self.operator.say(Level.ERROR, "Choose a pose in the list first.")
            return None
        return self.pose_list.get(chosen[0])

    def _poses(self) -> PosesController | None:
        if self.poses is None:
            self.poses = PosesController.with_file(self.operator, self._poses_file)
        return self.poses

    def _save_pose(self) -> None:
        self._sync_entries()  # the speed override a later "go to" uses
        self._poses().save(self.pose_name.get())

    def _go_to_pose(self) -> None:
        name = self._pose_choice()
        if name is not None:
            self._poses().go_to(name)

    def _rename_pose(self) -> None:
        name = self._pose_choice()
        if name is not None:
            self._poses().rename(name, self.pose_name.get())

    def _delete_pose(self) -> None:
        name = self._pose_choice()
        if name is not None:
            self._poses().delete(name)

    def _callback_failed(self, kind, error, trace) -> None:
        """A widget callback raised: the traceback goes to the program log, a sentence here."""
        log.error("callback failed", exc_info=(kind, error, trace))
        self.operator.say(Level.ERROR, f"That did not work ({kind.__name__}: {error}); details "
                          "are in the program log.")

    # ================================================================ the tick
    def _tick(self) -> None:
        self._after_id = None
        if self._closing:
            return
        if self.shown_after_s is None:
            self.shown_after_s = time.perf_counter() - self._started_s
            log.info("window shown after %.2f s", self.shown_after_s)
        try:
            self.operator.poll()
            self.kinematics.poll()
            self._render()
        except Exception:  # noqa: BLE001 - logged for engineers; the operator gets a sentence
            log.exception("rendering failed")
            self.operator.say(Level.ERROR, "The window could not show the latest state; "
                              "details are in the program log.")
        self._after_id = self.root.after(TICK_MS, self._tick)

    def _render(self) -> None:
        operator = self.operator
        if operator.model is not None and operator.model is not self._model:
            self._new_robot()
        if self._changed("revision", operator.revision):
            self._render_texts()
        if operator.model is not None:
            self._render_live()
            self._render_scene()
            self._render_plots()
            self._render_kinematics()
        if self.poses is not None and self._changed("poses", self._pose_key()):
            self._render_poses()
        if self._state_file is not None:
            now = time.perf_counter()
            if now - self._last_state_write >= STATE_EVERY_S:
                self._last_state_write = now
                self.write_state()

    def _changed(self, key, value) -> bool:
        if self._rendered.get(key, object()) == value:
            return False
        self._rendered[key] = value
        return True

    def _new_robot(self) -> None:
        operator = self.operator
        model = operator.model
        self._model = model
        self.root.title(f"{TITLE}: {model.name}")
        self.robot_var.set(operator.robot_choice)
        for key, widgets in self.entry_rows.items():
            visible = key in {f.key for f in operator.fields}
            for widget in widgets:
                widget.grid() if visible else widget.grid_remove()
        self._fill_entries()
        columns = ["#"] + [f"J{j + 1}" for j in range(model.n)] + [
            "limits", "dist. [s]", "configuration"]
        self.table.configure(columns=columns)
        widths = [28] + [68] * model.n + [130, 60, 140]
        for column, width in zip(columns, widths, strict=True):
            self.table.heading(column, text=column)
            self.table.column(column, width=width, anchor="e" if column[0] == "J" else "w",
                              stretch=column == "configuration")
        self._build_jog()
        self._build_live_bars()
        if model.position_only:
            self.step_box.pack(fill="x", pady=(4, 0))
        else:
            self.step_box.pack_forget()
        self.scene.set_robot(model)
        self._scene_key = None
        self._plotted = None
        self.poses = None
        self._rendered.pop("poses", None)
        self.pose_list.delete(0, "end")
        self._poses_tab_shown()
        if self.usable_after_s is None:
            self.usable_after_s = time.perf_counter() - self._started_s
            log.info("window usable after %.2f s", self.usable_after_s)
        self.entries["x"].focus_set()
        self.entries["x"].select_range(0, "end")

    def _fill_entries(self) -> None:
        for key, entry in self.entries.items():
            entry.delete(0, "end")
            entry.insert(0, self.operator.texts.get(key, ""))

    def _render_texts(self) -> None:
        operator = self.operator
        busy = operator.activity is not Activity.IDLE
        self.activity_label.configure(text=operator.activity.value.upper(),
                                      foreground="#1565c0" if busy else "#2e7d32")
        self.output_label.configure(text=operator.output_text())
        self.output_var.set(operator.output_name)
        for key, label in self.entry_errors.items():
            label.configure(text=operator.field_errors.get(key, ""))
        for key, label in self.setting_errors.items():
            if label.winfo_exists():
                label.configure(text=operator.setting_errors.get(key, ""))
        if self._changed("solve", id(operator.solve_view)):
            self._render_table()
        if self._changed("selected", operator.selected) and operator.selected is not None:
            iid = str(operator.selected)
            if self.table.exists(iid) and self.table.selection() != (iid,):
                self.table.selection_set(iid)
                self.table.see(iid)
        self._render_selection()
        entries = operator.log_entries
        if entries:
            last = entries[-1]
            colour = {Level.ERROR: ERROR_COLOUR, Level.WARNING: WARNING_COLOUR}.get(
                last.level, "black")
            self.status_label.configure(text=operator.status_line, fg=colour)
        if len(entries) != self._logged:
            self.log_text.configure(state="normal")
            for entry in entries[-min(len(entries), max(len(entries) - self._logged, 0)):]:
                tag = () if entry.level is Level.INFO else (entry.level.value,)
                self.log_text.insert("end", f"{entry.time_s - self._log_origin:8.1f} s  "
                                     f"{entry.text}\n", tag)
            self.log_text.configure(state="disabled")
            self.log_text.see("end")
            self._logged = len(entries)
        self._render_path()

    def _render_table(self) -> None:
        view = self.operator.solve_view
        self.table.delete(*self.table.get_children())
        if view is None:
            self.solve_label.configure(text="Type a target and press Solve.")
            return
        for row in view.rows:
            values = ([row.index] + [f"{v:.3f}" for v in row.joints_deg]
                      + [row.note, f"{row.distance_s:.3f}", row.configuration])
            self.table.insert("", "end", iid=str(row.index), values=values,
                              tags=() if row.valid else ("blocked",))
        self.solve_label.configure(
            text=f"{view.message} ({len(view.rows)} solutions, solved in "
                 f"{view.elapsed_s * 1000:.1f} ms)")

    def _render_selection(self) -> None:
        info = self.operator.selection_info()
        if info is None:
            self.selection_label.configure(text="")
            return
        text = (f"Selected {info.index}: manipulability {info.manipulability:.4f}, "
                f"condition number {info.condition_number:.1f}"
                + ("" if info.valid else " - blocked, cannot move there"))
        if info.warning:
            text += f"\nWARNING: {info.warning}"
        self.selection_label.configure(
            text=text, fg=WARNING_COLOUR if info.warning or not info.valid else "black")

    def _render_live(self) -> None:
        state = self.operator.live_state()
        if not self._changed("live", (state.joints_deg, state.output_text,
                                      state.tracking_error_deg, state.progress)):
            return
        for (value, bar, marker), q, (low, high) in zip(self.bars, state.joints_deg,
                                                        state.limits_deg, strict=True):
            value.configure(text=f"{q:8.2f}  [{low:.0f}..{high:.0f}] deg")
            x = (q - low) / (high - low) * (BAR_WIDTH + 96)
            bar.coords(marker, x, 0, x + 4, 12)
        tcp = "TCP  X {:9.2f}  Y {:9.2f}  Z {:9.2f} mm".format(*state.tcp_mm)
        if state.tcp_rpy_deg is not None:
            tcp += "\n     R {:9.3f}  P {:9.3f}  Y {:9.3f} deg".format(*state.tcp_rpy_deg)
        self.tcp_label.configure(text=tcp)
        tracking = ("tracking error: -" if state.tracking_error_deg is None
                    else f"tracking error: {state.tracking_error_deg:.4f} deg")
        self.tracking_label.configure(text=tracking)
        self.motion_progress.configure(value=state.progress or 0.0)

    def _render_scene(self) -> None:
        operator = self.operator
        key = (operator.q.tobytes(), operator.trace_revision, id(operator.target),
               id(operator.planned_path), self.paths.revision)
        fps = self.scene.fps()
        self.fps_label.configure(text="3D view: -" if fps is None else
                                 f"3D view: {fps:.0f} frames/s while moving")
        if key == self._scene_key:
            return
        self._scene_key = key
        trace = np.array(operator.trace) if operator.trace else None
        self.scene.update(operator.q, target=operator.target, path=operator.planned_path,
                          trace=trace, waypoints=self.paths.positions(),
                          reachable=self.paths.reachable)
        self.scene.draw()

    def _render_plots(self, force: bool = False) -> None:
        trajectory = self.operator.last_trajectory
        if self.view_tabs.index("current") != 1 or (trajectory is self._plotted and not force):
            return
        self._plotted = trajectory
        draw_trajectory(self.plot_figure, self.operator.model, trajectory, fontsize=8.0)
        self.plot_figure.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.1, hspace=0.12)
        self.plot_canvas.draw_idle()

    def _view_tab_changed(self) -> None:
        self._render_plots(force=True)
        if self.view_tabs.index("current") == KINEMATICS_TAB:
            self.kinematics.tab_shown()
            self._render_kinematics(force=True)

    def _refresh_kinematics(self) -> None:
        self.kinematics.refresh()
        self._render_kinematics()

    def _render_kinematics(self, force: bool = False) -> None:
        """Text and slice when they change, the marker when the joints move; only when shown."""
        if self.view_tabs.index("current") != KINEMATICS_TAB:
            return
        kinematics = self.kinematics
        if self._changed("kinematics", kinematics.revision) or force:
            failed = kinematics.state is KinematicsState.FAILED
            colour = ERROR_COLOUR if failed else "black"
            self.kinematics_label.configure(text=kinematics.message, fg=colour)
            self.kinematics_button.configure(text="Derive again" if failed else "Recompute slice")
            if self._changed("kinematics_lines", id(kinematics.lines)) or force:
                self._render_kinematics_text()
        if kinematics.slice is not self._slice_drawn or force:
            self._draw_slice()
        marker = kinematics.marker()
        if marker is not self._marker_drawn and self._marker_artist is not None:
            self._marker_drawn = marker
            if marker is None:
                self._marker_artist.set_data([], [])
                self._marker_text.set_text("")
            else:
                self._marker_artist.set_data([marker.x], [marker.y])
                self._marker_text.set_text(f"current: {marker.manipulability:.4f}, "
                                           f"condition number {marker.condition_number:.1f}")
            self.slice_canvas.draw_idle()

    def _render_kinematics_text(self) -> None:
        kinematics = self.kinematics
        text = self.kinematics_text
        text.configure(state="normal")
        text.delete("1.0", "end")
        if not kinematics.lines:
            text.insert("end", "deriving..." if kinematics.state is KinematicsState.DERIVING
                        else kinematics.message)
        for line in kinematics.lines:
            text.insert("end", line.text + "\n", (line.style.value,))
        text.configure(state="disabled")

    def _draw_slice(self) -> None:
        """The whole figure: the slice as an image with its colour bar, the marker on top."""
        import matplotlib

        view = self.kinematics.slice
        self._slice_drawn, self._marker_drawn = view, None
        figure = self.slice_figure
        figure.clear()
        axes = figure.add_subplot()
        if view is None:
            self._marker_artist = self._marker_text = None
            axes.set_axis_off()
            busy = self.kinematics.state in (KinematicsState.DERIVING, KinematicsState.READY)
            axes.text(0.5, 0.5, "deriving..." if busy else "no slice", ha="center",
                      va="center", transform=axes.transAxes, fontsize=11, color="#616161")
            self.slice_canvas.draw_idle()
            return
        half_x = (view.x[1] - view.x[0]) / 2
        half_y = (view.y[1] - view.y[0]) / 2
        colours = matplotlib.colormaps["viridis"].with_extremes(bad=UNREACHABLE_COLOUR)
        image = axes.imshow(view.values, origin="lower", cmap=colours, interpolation="nearest",
                            extent=(view.x[0] - half_x, view.x[-1] + half_x,
                                    view.y[0] - half_y, view.y[-1] + half_y),
                            aspect="equal" if view.unit == "mm" else "auto")
        bar = figure.colorbar(image, ax=axes, fraction=0.08, pad=0.02)
        bar.set_label(view.value_label, fontsize=7, labelpad=2)
        bar.ax.tick_params(labelsize=7)
        axes.set_xlabel(view.x_label, fontsize=8)
        axes.set_ylabel(view.y_label, fontsize=8)
        axes.tick_params(labelsize=7)
        axes.set_title(view.title, fontsize=8)
        (self._marker_artist,) = axes.plot([], [], linestyle="none", marker="o", markersize=9,
                                           markerfacecolor="none", markeredgecolor="red",
                                           markeredgewidth=2, label="current configuration")
        self._marker_text = axes.text(0.02, 0.02, "", transform=axes.transAxes, fontsize=7,
                                      bbox={"facecolor": "white", "alpha": 0.8,
                                            "edgecolor": "none"})
        self.slice_canvas.draw_idle()

    def _render_path(self) -> None:
        paths = self.paths
        text = "No path loaded." if not paths.waypoints else (
            f"{paths.source}: {len(paths.waypoints)} waypoints, "
            f"{int((~paths.reachable).sum())} unreachable; {paths.state.value}. "
            f"{paths.check_message}")
        self.path_label.configure(text=text)
        self.path_progress.configure(value=paths.progress())

    def _poses_tab_shown(self) -> None:
        if self.tools_tabs.index("current") == 1 and self.operator.model is not None:
            self._render_poses()

    def _pose_key(self):
        poses = self.poses
        return None if poses is None else (poses.revision, id(self._model))

    def _render_poses(self) -> None:
        if self.operator.model is None:
            return
        names = self._poses().names()
        self.pose_list.delete(0, "end")
        for name in names:
            self.pose_list.insert("end", name)
        self._rendered["poses"] = self._pose_key()

    # ================================================================ state and closing
    def state(self) -> dict:
        state = self.operator.state_dict()
        fps = self.scene.fps()
        state["window"] = {"title": self.root.title(), "shown_after_s": self.shown_after_s,
                           "usable_after_s": self.usable_after_s,
                           "view_fps": None if fps is None else round(fps, 1),
                           "kinematics": self.kinematics.state.value,
                           "path": {"waypoints": len(self.paths.waypoints),
                                    "state": self.paths.state.value,
                                    "progress": round(self.paths.progress(), 4)}}
        return state

    def write_state(self) -> None:
        from er50_gui.state_file import write_state

        try:
            write_state(self._state_file, self.state())
        except Exception as exc:  # noqa: BLE001 - a state file must never stop the window
            log.warning("state file: %s", exc)

    def close(self) -> None:
        """Stop the robot, cancel the tick, close the output, destroy the window."""
        if self._closing:
            return
        self._closing = True
        if self._after_id is not None:
            self.root.after_cancel(self._after_id)
            self._after_id = None
        self.operator.close()
        self.kinematics.close()
        if self._state_file is not None:
            self.write_state()
        self.root.destroy()
