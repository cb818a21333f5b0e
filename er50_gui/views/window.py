"""The operator's window: the panels laid out, the keyboard, the tick that renders the state.

No logic lives here: every event goes to a controller of the
:class:`~er50_gui.controllers.operator_state.OperatorState`, and a 40 Hz
``after()`` tick polls it and re-renders what changed. The 3D view redraws
through blitting only when the robot or what it shows changed.

Layout: a top bar (robot, output, activity, STOP, always in view); on the
left a column that scrolls when the window is short (target, move, and the
jog / named poses / path tabs); on the right the solutions table, the views
(3D, plots, kinematics) and the live state; at the bottom the status line
and the log. Usable from 1024 x 700 up.

Keyboard: Enter or Alt+S solves, Alt+M moves, Alt+U uses the current pose,
Alt+R goes to the robot choice, Escape stops, Ctrl+Q quits (asking while a
motion runs), F1..F6 jog (see :mod:`.jog_view`), F9 replays the path, F10
pauses what runs (a weld program or the replay), F11 resumes it.
"""

from __future__ import annotations

import logging
import time
import tkinter as tk
from pathlib import Path
from tkinter import ttk

import numpy as np
from matplotlib.backends.backend_tkagg import FigureCanvasTkAgg
from matplotlib.figure import Figure

from er50_gui.controllers.deadman import BEAT_S
from er50_gui.controllers.jog import JogMode
from er50_gui.controllers.motion_runner import ENABLING_KEY, Activity
from er50_gui.controllers.operator_log import Level
from er50_gui.controllers.settings import OVERRIDE_FIELD
from er50_gui.scene_artist import SceneArtist
from er50_gui.views import tk_dialogs
from er50_gui.views.guide_view import GuideView
from er50_gui.views.held_keys import HeldKey
from er50_gui.views.jog_view import JogView
from er50_gui.views.kinematics_view import KinematicsView
from er50_gui.views.live_view import LiveView
from er50_gui.views.path_view import PathView
from er50_gui.views.poses_view import PosesView
from er50_gui.views.program_view import ProgramView
from er50_gui.views.sensor_view import SensorView
from er50_gui.views.solutions_view import SolutionsView
from er50_gui.views.target_view import TargetView
from er50_gui.views.widgets import (
    DETAIL_COLOUR,
    ERROR_COLOUR,
    WARNING_COLOUR,
    FieldRow,
    ScrollableColumn,
    StatusText,
    Tooltip,
    configure_styles,
)
from motion.speed_cap import OperatingMode

log = logging.getLogger(__name__)

TITLE = "ER50 Controller"
TICK_MS = 25  # 40 Hz: poll the controllers, render, request a 3D frame
BEAT_MS = round(1000 * BEAT_S)  # the deadman's heartbeat (controllers/deadman.py)
STATE_EVERY_S = 0.25  # --state-file refresh period
LEFT_WIDTH_PX = 420
MIN_SIZE = (1024, 700)
START_SIZE = (1280, 800)  # at most; a smaller screen gets a window of its size
LEVEL_COLOURS = {Level.ERROR: ERROR_COLOUR, Level.WARNING: WARNING_COLOUR,
                 Level.DETAIL: DETAIL_COLOUR, Level.INFO: "black"}


class OperatorWindow:
    def __init__(self, root: tk.Tk, state, robot_choices, output_names, state_file=None,
                 started_s: float | None = None, path_file=None):
        self.root = root
        self.state = state
        self._state_file = state_file
        self._started_s = started_s if started_s is not None else time.perf_counter()
        self.shown_after_s: float | None = None  # first tick of the event loop
        self.usable_after_s: float | None = None  # robot loaded, form filled
        self.folders = {"path": str(Path.home()), "export": str(Path.home())}
        self._after_id = self._beat_id = None
        self._closing = False
        self._model = None
        self._rendered: dict = {}
        self._last_state_write = 0.0
        self._scene_key = None
        self._plotted = None
        self._logged = 0
        self._path_file = path_file  # opened once the first robot is loaded
        root.title(f"{TITLE}: loading")
        width = min(START_SIZE[0], root.winfo_screenwidth())
        height = min(START_SIZE[1], root.winfo_screenheight())
        root.geometry(f"{width}x{height}+0+0")
        root.minsize(*MIN_SIZE)
        configure_styles(root)
        self._build(robot_choices, output_names)
        root.protocol("WM_DELETE_WINDOW", self.quit)
        root.report_callback_exception = self._callback_failed
        root.bind_all("<Escape>", lambda _e: self.stop())
        root.bind_all("<Alt-s>", lambda _e: self.solve())
        root.bind_all("<Alt-m>", lambda _e: self.move())
        root.bind_all("<Alt-u>", lambda _e: self.use_current())
        root.bind_all("<Control-q>", lambda _e: self.quit())
        root.bind_all("<Alt-r>", lambda _e: self.robot_box.focus_set())
        root.bind("<FocusOut>", lambda _e: root.after_idle(self._focus_changed))
        root.bind_all("<F9>", lambda _e: self._path_key(self.state.path.replay))
        root.bind_all("<F10>", lambda _e: self._path_key(self.state.pause))
        root.bind_all("<F11>", lambda _e: self._path_key(self.state.resume))
        self._after_id = root.after(TICK_MS, self._tick)
        self._beat_id = root.after(BEAT_MS, self._beat)

    # ================================================================ building
    def _build(self, robot_choices, output_names) -> None:
        root = self.root
        root.columnconfigure(1, weight=1)
        root.rowconfigure(1, weight=1)
        self._build_top(robot_choices, output_names)
        self.left = ScrollableColumn(root, LEFT_WIDTH_PX)
        self.left.grid(row=1, column=0, sticky="ns", padx=(4, 0), pady=2)
        column = self.left.inner
        self.target_view = TargetView(column, self.state, self.solve, self.move,
                                      self.use_current)
        tabs = ttk.Notebook(column)
        tabs.pack(fill="x", pady=(6, 0))
        self.tools_tabs = tabs
        self.jog_tab = ttk.Frame(tabs, padding=4)
        self.poses_tab = ttk.Frame(tabs, padding=4)
        self.path_tab = ttk.Frame(tabs, padding=4)
        self.program_tab = ttk.Frame(tabs, padding=4)
        self.sensor_tab = ttk.Frame(tabs, padding=4)
        tabs.add(self.jog_tab, text="Jog")
        tabs.add(self.poses_tab, text="Named poses")
        tabs.add(self.path_tab, text="Path")
        tabs.add(self.program_tab, text="Program")
        tabs.add(self.sensor_tab, text="Sensor")
        jog_area = ttk.Frame(self.jog_tab)  # its buttons are rebuilt per robot: kept above
        jog_area.pack(fill="x")
        self.jog_view = JogView(jog_area, self.state)
        self.guide_view = GuideView(self.jog_tab, self.state)  # hand guiding: a way to jog
        self.poses_view = PosesView(self.poses_tab, self.state)
        self.path_view = PathView(self.path_tab, self.state, self.folders, self._sync)
        self.program_view = ProgramView(self.program_tab, self.state, self.folders)
        self.sensor_view = SensorView(self.sensor_tab, self.state)
        # The pose file is read when the operator looks at the poses, not at start-up.
        tabs.bind("<<NotebookTabChanged>>", lambda _e: self._render_poses())

        right = ttk.Frame(root, padding=(4, 2))
        right.grid(row=1, column=1, sticky="nsew")
        right.columnconfigure(0, weight=1)
        right.rowconfigure(1, weight=1)
        self.solutions_view = SolutionsView(right, self.state)
        middle = ttk.Frame(right)
        middle.grid(row=1, column=0, sticky="nsew", pady=(4, 0))
        middle.columnconfigure(0, weight=1)
        middle.rowconfigure(0, weight=1)
        self._build_views(middle)
        self.live_view = LiveView(middle, self.state)
        self.live_view.box.grid(row=0, column=1, sticky="nsew", padx=(6, 0))
        self._build_bottom()

    def _build_top(self, robot_choices, output_names) -> None:
        bar = ttk.Frame(self.root, padding=(6, 4))
        bar.grid(row=0, column=0, columnspan=2, sticky="ew")
        bar.columnconfigure(5, weight=1)
        ttk.Label(bar, text="Robot:", underline=0).grid(row=0, column=0)
        self.robot_var = tk.StringVar(value=self.state.runner.robot_choice)
        robots = ttk.Combobox(bar, textvariable=self.robot_var, values=list(robot_choices),
                              width=8, state="readonly")
        self.robot_box = robots
        robots.grid(row=0, column=1, padx=(2, 4))
        robots.bind("<<ComboboxSelected>>", lambda _e: self._choose_robot(self.robot_var.get()))
        self.open_robot_button = ttk.Button(bar, text="Open robot YAML...",
                                            command=self._open_robot_file)
        self.open_robot_button.grid(row=0, column=2, padx=(0, 12))
        ttk.Label(bar, text="Output:").grid(row=0, column=3)
        self.output_var = tk.StringVar(value=self.state.runner.output_name)
        outputs = ttk.Combobox(bar, textvariable=self.output_var, values=list(output_names),
                               width=6, state="readonly")
        outputs.grid(row=0, column=4, padx=(2, 8))
        outputs.bind("<<ComboboxSelected>>",
                     lambda _e: self.state.runner.choose_output(self.output_var.get()))
        self.output_label = StatusText(bar, lines=1, width_px=2000, width=38)
        self.output_label.grid(row=0, column=5, sticky="w")
        self.activity_label = tk.Label(bar, text="", width=10, font=("TkDefaultFont", 10, "bold"))
        self.activity_label.grid(row=0, column=6, padx=6)
        self.stop_button = tk.Button(bar, text="STOP (Esc)", bg="#c62828", fg="white",
                                     activebackground="#e53935", activeforeground="white",
                                     font=("TkDefaultFont", 11, "bold"), width=11,
                                     command=self.stop)
        self.stop_button.grid(row=0, column=7)
        self.record_var = tk.BooleanVar(value=False)
        ttk.Checkbutton(bar, text="Record", variable=self.record_var,
                        command=self._toggle_record).grid(row=1, column=0, sticky="w")
        ttk.Button(bar, text="Recordings folder...", command=self._choose_recordings).grid(
            row=1, column=1, columnspan=2, sticky="w", pady=(2, 0))
        self.record_label = StatusText(bar, lines=1, width_px=2000, width=60)
        self.record_label.grid(row=1, column=3, columnspan=3, sticky="w")
        self._build_mode(bar)

    def _build_mode(self, bar) -> None:
        """The operating mode, always in sight, and the enabling (hold-to-run) button and key."""
        box = ttk.Frame(bar)
        box.grid(row=1, column=6, columnspan=2, sticky="e", pady=(2, 0))
        ttk.Label(box, text="Mode:").pack(side="left")
        self.mode_var = tk.StringVar(value=self.state.runner.mode.value.upper())
        modes = ttk.Combobox(box, textvariable=self.mode_var, width=5, state="readonly",
                             values=[m.value.upper() for m in OperatingMode])
        modes.pack(side="left", padx=(2, 4))
        modes.bind("<<ComboboxSelected>>", lambda _e: self._choose_mode(self.mode_var.get()))
        self.hold_button = tk.Button(box, text=f"Hold to run ({ENABLING_KEY})", width=16)
        self.hold_button.pack(side="left")
        override = ttk.Frame(box)
        override.pack(side="left", padx=(8, 0))
        settings = self.state.settings
        self.override_row = FieldRow(override, 0, OVERRIDE_FIELD.label, width=5,
                                     label_width=11, reason_beside=False,
                                     on_change=lambda text: settings.set_text(
                                         OVERRIDE_FIELD.key, text))
        self.override_row.set_text(settings.texts[OVERRIDE_FIELD.key])
        Tooltip(self.override_row.label, "Scales every automatic motion: Move, Go to, replays "
                "and their approach, programs, regains (1-100 %)")
        self.hold_button.bind("<ButtonPress-1>", lambda _e: self._hold(True))
        self.hold_button.bind("<ButtonRelease-1>", lambda _e: self._hold(False))
        self._enabling_key = HeldKey(self.root, lambda e: e.keysym == ENABLING_KEY or None,
                                     lambda _k: self._hold(True), lambda _k: self._hold(False))
        Tooltip(self.hold_button, "T1 and T2: Move, Go to, replays and programs run only while "
                "this button (or the key) is held; letting go stops them along the path")

    def _choose_mode(self, text: str) -> None:
        self.state.runner.set_mode(OperatingMode(text.lower()))
        self._render()

    def _hold(self, held: bool) -> None:
        self.state.runner.enable(held)
        self._render_top()

    def _build_views(self, parent) -> None:
        tabs = ttk.Notebook(parent)
        tabs.grid(row=0, column=0, sticky="nsew")
        self.view_tabs = tabs
        self.scene_tab = ttk.Frame(tabs)
        self.plots_tab = ttk.Frame(tabs)
        self.kinematics_tab = ttk.Frame(tabs, padding=2)
        tabs.add(self.scene_tab, text="3D view")
        tabs.add(self.plots_tab, text="Plots")
        tabs.add(self.kinematics_tab, text="Kinematics")
        self.figure = Figure(figsize=(4.4, 3.6), dpi=80)
        self.figure.subplots_adjust(left=0, right=1, top=1, bottom=0)
        self.canvas = FigureCanvasTkAgg(self.figure, master=self.scene_tab)
        self.canvas.get_tk_widget().pack(fill="both", expand=True)
        self.scene = SceneArtist(self.figure)
        self.scene.attach(self.canvas)
        self.plot_figure = Figure(figsize=(4.4, 3.6), dpi=80)
        self.plot_canvas = FigureCanvasTkAgg(self.plot_figure, master=self.plots_tab)
        self.plot_canvas.get_tk_widget().pack(fill="both", expand=True)
        self.kinematics_view = KinematicsView(self.kinematics_tab, self.state)
        tabs.bind("<<NotebookTabChanged>>", lambda _e: self._view_tab_changed())

    def _build_bottom(self) -> None:
        bottom = ttk.Frame(self.root, padding=(4, 0, 4, 4))
        bottom.grid(row=2, column=0, columnspan=2, sticky="ew")
        bottom.columnconfigure(0, weight=1)
        self.status_label = StatusText(bottom, lines=1, width_px=4000, relief="sunken",
                                       font=("TkDefaultFont", 10, "bold"))
        self.status_label.grid(row=0, column=0, columnspan=2, sticky="ew")
        self.log_text = tk.Text(bottom, height=3, wrap="word", state="disabled",
                                font=("TkDefaultFont", 9))
        self.log_text.grid(row=1, column=0, sticky="ew")
        for level, colour in LEVEL_COLOURS.items():
            self.log_text.tag_configure(level.value, foreground=colour)
        scroll = ttk.Scrollbar(bottom, orient="vertical", command=self.log_text.yview)
        scroll.grid(row=1, column=1, sticky="ns")
        self.log_text.configure(yscrollcommand=scroll.set)

    # ================================================================ events
    def _sync(self) -> None:
        """Every field's text to its controller before a command reads them."""
        self.target_view.sync()
        self.jog_view.sync()
        self.guide_view.sync()
        self.state.settings.set_text(OVERRIDE_FIELD.key, self.override_row.entry.get())

    def solve(self) -> None:
        self._sync()
        self.state.target.solve()
        self._render()  # show the table now, not at the next tick

    def move(self) -> None:
        self._sync()
        self.state.target.move()
        self._render()

    def stop(self) -> None:
        self.state.stop()
        self._render()

    def _focus_changed(self) -> None:
        try:
            inside = self.root.focus_get() is not None
        except KeyError:  # a focus on a widget Tk has no name for (a combobox's list)
            inside = True
        if not inside:
            self.jog_view.focus_lost()
            self.guide_view.focus_lost()
            self._enabling_key.focus_lost()  # a held key's release would never arrive

    def _path_key(self, command) -> str:
        self._sync()
        command()
        self._render()
        return "break"  # F10 would otherwise look for a menu bar

    def use_current(self) -> None:
        if self.state.target.use_current_pose():
            self.target_view.fill()

    def _choose_robot(self, choice: str) -> None:
        if not self.state.runner.choose_robot(choice):
            self.robot_var.set(self.state.runner.robot_choice)

    def _open_robot_file(self) -> None:
        path = tk_dialogs.ask_open_file(self.root, title="Robot file",
                                        initialdir=self.folders.get("robot"),
                                        filetypes=[("Robot YAML", "*.yaml"), ("All files", "*")])
        if path:
            self.folders["robot"] = str(Path(path).parent)
            self._choose_robot(path)

    def _callback_failed(self, kind, error, trace) -> None:
        """A widget callback raised: the traceback goes to the program log, a sentence here."""
        log.debug("callback failed", exc_info=(kind, error, trace))
        log.error("a window callback failed: %s: %s", kind.__name__, error)
        self.state.log.say(Level.ERROR, f"That did not work ({kind.__name__}: {error}); details "
                           "are in the program log.")

    def _view_tab_changed(self) -> None:
        if self.view_tabs.select() == str(self.kinematics_tab):
            self.kinematics_view.shown()
        self._render_plots(force=True)

    # ================================================================ the tick
    def _tick(self) -> None:
        self._after_id = None
        if self._closing:
            return
        if self.shown_after_s is None:
            self.shown_after_s = time.perf_counter() - self._started_s
            log.info("window shown after %.2f s", self.shown_after_s)
        try:
            self.state.poll()
            self._render()
        except Exception as exc:  # noqa: BLE001 - logged for engineers; the operator gets a sentence
            log.debug("rendering failed", exc_info=True)
            log.error("rendering failed: %s: %s", type(exc).__name__, exc)
            self.state.log.say(Level.ERROR, "The window could not show the latest state; "
                               "details are in the program log.")
        self._after_id = self.root.after(TICK_MS, self._tick)

    def _beat(self) -> None:
        """The deadman's heartbeat, from the event loop itself: a loop too busy to take a
        release is one that stops beating, and the held controls are released."""
        self._beat_id = None
        if self._closing:
            return
        self.state.runner.deadman.beat()
        self._beat_id = self.root.after(BEAT_MS, self._beat)

    def _render(self) -> None:
        state = self.state
        model = state.runner.model
        if model is not None and model is not self._model:
            self._new_robot()
        self._render_top()
        self.target_view.render()
        self.jog_view.render()
        self.guide_view.render()
        if model is not None:
            self.solutions_view.render()
            self.path_view.render()
            self.program_view.render()
            self.sensor_view.render()
            self.live_view.render(self.scene.fps())
            self._render_scene()
            self._render_plots()
            if self.view_tabs.select() == str(self.kinematics_tab):
                self.kinematics_view.render()
            self._render_poses()
        self._render_log()
        if self._state_file is not None:
            now = time.perf_counter()
            if now - self._last_state_write >= STATE_EVERY_S:
                self._last_state_write = now
                self.write_state()

    def _new_robot(self) -> None:
        """Every panel built for the new robot before any is shown: no half-drawn window."""
        state = self.state
        model = state.runner.model
        self._model = model
        self.target_view.robot_changed()
        self.jog_view.robot_changed()
        self.live_view.robot_changed()
        self.solutions_view.robot_changed()
        self.path_view.robot_changed()
        self.scene.set_robot(model)
        self._scene_key = self._plotted = None
        self.root.title(f"{TITLE}: {model.name}")
        self.robot_var.set(state.runner.robot_choice)
        self.root.update_idletasks()  # the new panels are laid out and mapped before use
        if self.usable_after_s is None:
            self.usable_after_s = time.perf_counter() - self._started_s
            log.info("window usable after %.2f s", self.usable_after_s)
            if self._path_file is not None:
                self.state.path.open_csv(self._path_file)
                self.tools_tabs.select(self.path_tab)
        self.root.after_idle(state.runner.warm_up)  # once this screen is drawn
        self.target_view.focus_first()

    def _toggle_record(self) -> None:
        recording = self.state.recording
        if self.record_var.get():
            recording.start()
        else:
            recording.stop()
        self._render_top()

    def _choose_recordings(self) -> None:
        folder = tk_dialogs.ask_directory(self.root, mustexist=False,
                                          initialdir=str(self.state.recording.folder),
                                          title="Folder for recordings (MCAP)")
        if folder:
            self.state.recording.set_folder(folder)
            self._render_top()

    def _render_top(self) -> None:
        recording = self.state.recording
        self.record_var.set(recording.on)
        self.record_label.show(f"recording to {recording.last_path}" if recording.on
                               else f"recordings go to {recording.folder}")
        runner = self.state.runner
        busy = runner.activity is not Activity.IDLE
        self.activity_label.configure(text=runner.activity.value.upper(),
                                      fg="#1565c0" if busy else "#2e7d32")
        self.output_label.show(runner.output_text())
        self.output_var.set(runner.output_name)
        self.mode_var.set(runner.mode.value.upper())
        self.override_row.mark(self.state.settings.errors.get(OVERRIDE_FIELD.key, ""))
        self.hold_button.configure(
            state="normal" if runner.mode.hold_to_run else "disabled",
            relief="sunken" if runner.enabled else "raised",
            bg="#fbc02d" if runner.enabled else self.root.cget("bg"))

    def _render_log(self) -> None:
        operator_log = self.state.log
        self.status_label.show(operator_log.status_line,
                               LEVEL_COLOURS.get(operator_log.status_level, "black"))
        if self._rendered.get("log") == operator_log.revision:
            return
        self._rendered["log"] = operator_log.revision
        entries = operator_log.entries
        new = entries[-min(len(entries), max(operator_log.revision - self._logged, 0)):]
        self._logged = operator_log.revision
        self.log_text.configure(state="normal")
        for entry in new:
            self.log_text.insert("end", f"{entry.time_s - operator_log.started_s:8.1f} s  "
                                 f"{entry.text}\n", (entry.level.value,))
        self.log_text.configure(state="disabled")
        self.log_text.see("end")

    def _render_scene(self) -> None:
        state, runner = self.state, self.state.runner
        path = runner.planned_path
        key = (runner.q.tobytes(), runner.trace_revision, id(state.target.target),
               id(path), state.path.revision, state.sensors.key())
        if key == self._scene_key:
            return
        self._scene_key = key
        trace = np.array(runner.trace) if runner.trace else None
        self.scene.update(runner.q, target=state.target.target, path=path,
                          trace=trace, waypoints=state.path.positions(),
                          reachable=state.path.reachable, marks=state.sensors.marks())
        self.scene.draw()

    def _render_plots(self, force: bool = False) -> None:
        from programs.trajectory_plot import draw_trajectory

        trajectory = self.state.runner.last_trajectory
        if self.view_tabs.select() != str(self.plots_tab) or \
                (trajectory is self._plotted and not force) or self.state.runner.model is None:
            return
        self._plotted = trajectory
        draw_trajectory(self.plot_figure, self.state.runner.model, trajectory, fontsize=8.0)
        self.plot_figure.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.1,
                                         hspace=0.12)
        self.plot_canvas.draw_idle()

    def _render_poses(self) -> None:
        if self.tools_tabs.select() == str(self.poses_tab) and self.state.runner.model:
            self.poses_view.render()

    # ================================================================ state and closing
    def window_state(self) -> dict:
        state = self.state.state_dict()
        fps = self.scene.fps()
        state["window"] = {"title": self.root.title(), "shown_after_s": self.shown_after_s,
                           "usable_after_s": self.usable_after_s,
                           "view_fps": None if fps is None else round(fps, 1),
                           "kinematics": self.state.kinematics.state.value,
                           "geometry": self.root.winfo_geometry(),
                           "controls": {name: [widget.winfo_rootx(), widget.winfo_rooty(),
                                               widget.winfo_width(), widget.winfo_height()]
                                        for name, widget in (
                                            ("stop", self.stop_button),
                                            ("open_robot", self.open_robot_button),
                                            ("hold", self.hold_button),
                                            ("guide", self.guide_view.guide_button),
                                            ("jog_step", self.jog_view.mode_buttons[
                                                JogMode.INCREMENTAL]))}}
        return state

    def write_state(self) -> None:
        from er50_gui.controllers.state_file import write_state

        try:
            write_state(self._state_file, self.window_state())
        except Exception as exc:  # noqa: BLE001 - a state file must never stop the window
            log.warning("state file: %s", exc)

    def quit(self) -> None:
        """Ctrl+Q and the close button: ask first while a motion runs (it is stopped)."""
        if self.state.runner.moving and not self.confirm_quit():
            return
        self.close()

    def confirm_quit(self) -> bool:
        return tk_dialogs.ask_yes_no(self.root, TITLE, "A motion is running. Stop the robot and "
                                     "quit?")

    def close(self) -> None:
        """Stop the robot, cancel the tick, close the output, destroy the window."""
        if self._closing:
            return
        self._closing = True
        for after_id in (self._after_id, self._beat_id):
            if after_id is not None:
                self.root.after_cancel(after_id)
        self._after_id = self._beat_id = None
        self.state.close()
        if self._state_file is not None:
            self.write_state()
        self.root.destroy()
