"""Sensing for the window's programs: which output senses, the torch, the run's sensor.

No tkinter here. The engine, the sensors and the nominal touch are the CLI's
(:mod:`programs.touch`); this module only puts them on the window's output, which
streams in a process of its own: on ``sim`` the child reads the wire's contact at every
sample of a search and stops there (:mod:`outputs.process_child`), and
:class:`programs.touch.SimTouch` reads that reading through the ProcessOutput as it
reads the sim itself on the CLI. ``none`` senses nothing: a program with a search, seam
tracking or a contact force is refused with the CLI's sentence
(:func:`programs.touch.check_sensing`, :func:`programs.touch.correction_refused`). Seam
tracking and contact force are the CLI's hooks on the same output
(:func:`run_tracking`): their corrections run in its child.
"""

from __future__ import annotations

import numpy as np

from errors import InputError


def refusal(program, output_name: str) -> tuple[InputError, int | None] | None:
    """Why ``program``'s sensing (its searches, seam tracking, a contact force) cannot run on
    this output (the CLI's sentence) and the step key to mark, or None."""
    from programs.touch import check_sensing, correction_refused

    try:
        check_sensing(program, output_name)
    except InputError as exc:
        return exc, search_line(program)
    refused = correction_refused(program, output_name)
    if refused is not None:
        return InputError(refused[1]), refused[0]
    return None


def search_line(program) -> int | None:
    """The step key of the program's first search (where a refusal is marked)."""
    from programs.touch import searches

    found = searches(program)
    return None if not found else found[0].line


def torch_needed(program, cell, output_name: str, carried) -> np.ndarray | None:
    """The cell tool the sim's robot must carry for the program's searches (its wire tip is
    what touches), else for its pressed moves (what presses, beyond the flange's sensor), as
    the CLI's run takes it, when it does not carry it yet (``carried``); None otherwise."""
    from programs.touch import contact_tool, search_tool

    tool = None
    if output_name == "sim":
        tool = search_tool(program, cell)
        tool = contact_tool(program, cell) if tool is None else tool
    if tool is None or (carried is not None and np.allclose(carried, tool, atol=1e-12)):
        return None
    return tool


class RunSensing:
    """One run's touch sensing: the nominal touch (the planner's model) and the sensor the
    engine reads (sim: the contact read in the output's process; ros/ros2: the search's
    digital input). Made in the worker with the pre-check; :meth:`close` after the run."""

    def __init__(self, model, output, output_name: str, program, cell, scene, urdf):
        from programs.touch import NominalTouch, search_tool

        if output_name != "sim":  # the torch in the planner's model, as the CLI has it
            from outputs.pybullet.urdf_source import urdf_for

            urdf = urdf_for(model, None, search_tool(program, cell)).path
        self.model, self.output, self.output_name = model, output, output_name
        self.nominal = NominalTouch(model, scene, urdf)

    def unmet(self, plan, program) -> tuple[int, str] | None:
        """(line, sentence) of a planned search that meets no weldable part, or None."""
        from programs.touch import unmet_search

        return unmet_search(plan, self.nominal, program)

    def sensor(self, io, program):
        """The engine's sensor for a run of ``program`` (its output's collision model back
        to the nominal parts: a run before shifted them)."""
        from programs.touch import InputTouch, SimTouch

        touch = SimTouch(self.model, self.output, self.nominal) if self.output_name == "sim" \
            else InputTouch(self.model, self.output, io, self.nominal)
        touch.use_program(program)
        return touch

    def close(self) -> None:
        self.nominal.close()


def run_tracking(output, output_name: str, sensors, control):
    """The engine's ``(tracking, on_motion)`` for a run in the window: on ``sim`` the CLI's
    own (:func:`programs.runner.tracking_events`, :func:`programs.runner.expect_motion`) on
    the ProcessOutput, whose child arms the same SeamCorrection (or ContactCorrection) and
    reports the seam or the contact lost back (the engine's stop: the arc off, then the
    controlled stop). Elsewhere (None, None): the engine's own refusal."""
    from programs.runner import expect_motion, tracking_events

    if output_name != "sim" or output is None or not hasattr(output, "track"):
        return None, None
    return tracking_events(output, sensors, control), lambda item: expect_motion(output, item)


def run_seam(output):
    """The engine's ``seam()`` for a run with tracking in the window: the child's seam
    tracking, whose state a pause keeps and its resume goes on from (the CLI's, as
    :func:`programs.runner.run_program` gives it)."""
    return lambda: getattr(output, "tracking", None)


def end_tracking(output) -> None:
    """A run's seam tracking and contact force end with it (in the output's child)."""
    if output is not None and getattr(output, "tracking", None) is not None:
        output.track(None)
    if output is not None and getattr(output, "pressing", None) is not None:
        output.press(None)
