"""The Sensor tab's readings, display-free: what the run's sensors found, source by source.

No tkinter here. A reading source (:class:`ReadingSource`) gives sections (a title,
column headings, rows of text in operator units) and marks for the 3D view (points and
frames, world [m]); the tab and the 3D view show every source's, in the order they were
added. Touch sensing is the first source (:class:`TouchReadings`), seam tracking's laser
line the second (:class:`LaserReadings`: the latest reading from the output's process,
its profile plotted by the tab), a contact force the third (:class:`ContactReadings`: the
flange's force/torque sensor and the force held); another sensor is one more source given
to :meth:`SensorController.add`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from units import m_to_mm, pose_to_operator

DECIMALS_MM = 4  # shown to 0.1 µm: what is shown equals what was found within 0.001 mm
DECIMALS_DEG = 4
DECIMALS_N = 2  # forces [N] and torques [N m]: 0.01, far within a force's 10 % tolerance


@dataclass(frozen=True)
class Section:
    """One table of the tab: its rows as the operator reads them."""

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    empty: str = "none yet"  # what the table says without a row


@dataclass(frozen=True)
class Marks:
    """What the 3D view draws for a source, world [m]."""

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (k, 3)
    frames: tuple[np.ndarray, ...] = ()  # (4, 4) world -> each frame


class ReadingSource(Protocol):
    def key(self) -> object:
        """Changes whenever its sections or marks do (the tab redraws on a change)."""

    def sections(self) -> list[Section]:
        """Its tables, in order."""

    def marks(self) -> Marks:
        """Its points and frames for the 3D view."""


class SensorController:
    """Every reading source of the window, in the order added."""

    def __init__(self, sources=()):
        self.sources: list[ReadingSource] = list(sources)

    def add(self, source: ReadingSource) -> None:
        self.sources.append(source)

    def key(self) -> tuple:
        return tuple(source.key() for source in self.sources)

    def sections(self) -> list[Section]:
        return [section for source in self.sources for section in source.sections()]

    def marks(self) -> Marks:
        """Every source's marks together."""
        marks = [source.marks() for source in self.sources]
        points = [m.points for m in marks if len(m.points)]
        return Marks(np.concatenate(points) if points else np.zeros((0, 3)),
                     tuple(f for m in marks for f in m.frames))

    def profile(self):
        """The first source's profile for the tab's plot (a LaserProfile), or None."""
        for source in self.sources:
            profile = getattr(source, "profile", lambda: None)()
            if profile is not None:
                return profile
        return None

    def state_dict(self) -> list[dict]:
        """The tables as plain data (the window's state file)."""
        return [{"title": s.title, "columns": list(s.columns), "rows": [list(r) for r in s.rows]}
                for s in self.sections()]


def _mm(value_m) -> str:
    return f"{float(m_to_mm(value_m)):.{DECIMALS_MM}f}"


class TouchReadings:
    """Touch sensing's readings of the current run (cleared when the next run starts): each
    search's found point in its work object's frame and its offset from the nominal part
    along the search, and each work-object shift applied, with the corrected frames."""

    TOUCHES = ("search", "work object", "x [mm]", "y [mm]", "z [mm]", "offset [mm]")
    SHIFTS = ("work object", "line", "dx [mm]", "dy [mm]", "dz [mm]", "roll [deg]",
              "pitch [deg]", "yaw [deg]")

    def __init__(self, program):
        self.program = program  # er50_gui.controllers.program.ProgramController

    def key(self) -> object:
        touches, run = self.program.touches, self.program.run_program
        return (self.program.run_id, tuple(touches), id(run))

    def touches(self) -> list[tuple[str, str, np.ndarray, float]]:
        """(search, work object, found point in its frame [m], offset along the search [m])
        of each touch found, in the order found."""
        from programs.touch import searches

        run = self.program.run_program
        specs = {} if run is None else {m.search.name: m.search for m in searches(run)}
        out = []
        for name, found in self.program.touches.items():
            spec = specs[name]
            frame = np.eye(4) if spec.wobj_frame is None else spec.wobj_frame
            local = np.linalg.inv(frame) @ np.append(found.found, 1.0)
            offset = float((found.found - found.nominal) @ spec.direction)
            out.append((name, spec.wobj or "world", local[:3], offset))
        return out

    def shifts(self) -> list:
        """The shifts applied in the current run (programs.resolve.AppliedShift)."""
        run = self.program.run_program
        return [] if run is None or not self.program.touches else \
            [s for s in run.shifts if s.applied]

    def sections(self) -> list[Section]:
        from programs.language.structure import listing_line

        touches = tuple((name, wobj, *(_mm(v) for v in point), _mm(offset))
                        for name, wobj, point, offset in self.touches())
        rows = []
        for shift in self.shifts():
            xyz_mm, rpy_deg = pose_to_operator(np.linalg.inv(shift.nominal) @ shift.frame)
            rows.append((shift.wobj, str(listing_line(self.program.run_program, shift.line)),
                         *(f"{v:.{DECIMALS_MM}f}" for v in xyz_mm),
                         *(f"{v:.{DECIMALS_DEG}f}" for v in rpy_deg)))
        return [Section("Touches found (in the work object's frame)", self.TOUCHES, touches),
                Section("Work-object shifts applied (in the work object's frame)",
                        self.SHIFTS, tuple(rows))]

    def marks(self) -> Marks:
        found = [f.found for f in self.program.touches.values()]
        return Marks(np.array(found) if found else np.zeros((0, 3)),
                     tuple(s.frame for s in self.shifts()))


@dataclass(frozen=True)
class LaserProfile:
    """The laser line's latest profile for the tab's plot, in the sensor's frame [mm]."""

    across_mm: np.ndarray  # (rays,) each ray's lateral position
    depth_mm: np.ndarray  # (rays,) its hit below the line point along the rays (NaN: none)
    root_mm: tuple[float, float] | None  # (lateral, depth) of the root found, or None


class LaserReadings:
    """Seam tracking's latest laser reading (``view()``: the output's ``seam_view()``, the
    child's latest SeamView, or None): its status, the root found and the tracker's
    correction across the seam and in height, and the profile for the plot."""

    COLUMNS = ("status", "root across [mm]", "root up [mm]", "correction across [mm]",
               "correction up [mm]")

    def __init__(self, view):
        self.view = view  # () -> SeamView or None

    def key(self) -> object:
        view = self.view()
        return None if view is None else id(view)

    def correction_mm(self, view=None) -> tuple[float, float] | None:
        """The tracker's correction (across the seam, up) [mm] at the latest reading."""
        view = self.view() if view is None else view
        if view is None or view.reading is None or view.reading.frame is None:
            return None
        frame, correction = view.reading.frame, np.asarray(view.step.correction, float)
        return (float(m_to_mm(correction @ frame.lateral)),
                float(m_to_mm(-(correction @ frame.axis))))

    def sections(self) -> list[Section]:
        view = self.view()
        if view is None or view.reading is None:
            return []  # no table before seam tracking's first reading
        reading = view.reading
        found = reading.found
        correction = self.correction_mm(view)
        row = (reading.status.name,
               _mm(reading.lateral_m) if found else "-",
               _mm(reading.height_m) if found else "-",
               *(("-", "-") if correction is None else
                 (f"{v:.{DECIMALS_MM}f}" for v in correction)))
        return [Section("Laser line (seam tracking)", self.COLUMNS, (row,))]

    def profile(self) -> LaserProfile | None:
        view = self.view()
        if view is None or view.reading is None or view.reading.profile_m is None:
            return None
        reading = view.reading
        profile = m_to_mm(np.asarray(reading.profile_m, dtype=float))
        root = None if not reading.found else (float(m_to_mm(reading.lateral_m)),
                                               float(m_to_mm(-reading.height_m)))
        return LaserProfile(profile[:, 0], profile[:, 1], root)

    def marks(self) -> Marks:
        view = self.view()
        if view is None or view.reading is None or view.reading.root is None:
            return Marks()
        return Marks(np.array([view.reading.root]))


class ContactReadings:
    """A contact force's latest sample (``view()``: the output's ``contact_view()``, the
    child's latest ContactView, or None): its state, the set and measured normal force and
    the correction along the pressing direction, and the flange sensor's force/torque then
    (the tool's weight compensated, the flange's frame)."""

    CONTACT = ("state", "set [N]", "measured [N]", "offset [mm]")
    WRENCH = ("Fx [N]", "Fy [N]", "Fz [N]", "Tx [N m]", "Ty [N m]", "Tz [N m]")

    def __init__(self, view):
        self.view = view  # () -> ContactView or None

    def key(self) -> object:
        view = self.view()
        return None if view is None else id(view)

    def sections(self) -> list[Section]:
        view = self.view()
        if view is None:
            return []  # no table before a contact force's first sample
        newton = f".{DECIMALS_N}f"
        contact = (view.state.name, format(view.force_n, newton),
                   format(view.normal_force_n, newton), _mm(view.offset_m))
        wrench = tuple(format(float(v), newton) for v in (*view.wrench.force_n,
                                                          *view.wrench.torque_nm))
        return [Section("Contact force (along the pressing direction)", self.CONTACT,
                        (contact,)),
                Section("Flange force/torque (flange frame)", self.WRENCH, (wrench,))]

    def marks(self) -> Marks:
        return Marks()
