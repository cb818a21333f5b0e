"""What every output offers the code that moves a robot: one Protocol.

:class:`outputs.base.Output` implements it for every transport (none, sim, ros, ros2), and
:class:`outputs.process_output.ProcessOutput` for an output run in a child process (the
window's). Callers (the CLI, the program runner, the window's motion runner) hold a
:class:`MotionOutput`, never a concrete class, so what one of them checks (the scene, the
URDF) is what every output has; ``tests/test_output_interface.py`` holds each implementation
to these signatures.

A stop is asked with its kind only (``stop(StopKind)``): the output computes the stopping
segment itself (:mod:`motion.stopping`, numpy only), because only the output knows which
sample was the last delivered when the request arrives (a child process or a ROS node
whose parent died computes the same stop).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from motion.stopping import StopKind
from outputs.streaming import precise_sleep


@runtime_checkable
class MotionOutput(Protocol):
    name: str  # "none", "sim", "ros", "ros2"
    model: object  # the robot model it moves

    @property
    def scene(self):
        """The :class:`~outputs.scene.Scene` it checks collisions against (None: none)."""

    @property
    def urdf_path(self) -> Path | None:
        """The URDF it loads and checks collisions with (None: none)."""

    def open(self, start_q=None) -> None:
        """Open (idempotent); ``start_q`` [rad] declares where the robot is. OutputError if
        it cannot be reached."""

    def prepare(self) -> int:
        """A run token taken when the operator asks for a move (a stop from then counts)."""

    def stream(self, trajectory, on_sample: Callable | None = None,
               clock: Callable[[], float] = time.monotonic,
               sleep: Callable[[float], None] = precise_sleep, token: int | None = None,
               check_ahead: bool = False):
        """Deliver a trajectory in real time; a StreamResult, never an exception for a
        refusal or a failure. ``on_sample(index, t, q)`` hears every sample delivered."""

    def send(self, time_s: float, q) -> None:
        """One sample at once [s, rad] (holding, tests); SafetyError if refused."""

    def stop(self, kind: StopKind = StopKind.STOP) -> None:
        """From any thread, never waiting: the stream decelerates along its path to rest."""

    def status(self):
        """An :class:`~outputs.base.OutputStatus` snapshot; never waits."""

    def measured_q(self) -> np.ndarray | None:
        """Joints read back [rad], else the last sample delivered."""

    def observe(self, observer) -> None:
        """A recorder to tell of every plan, command, reading and result (None: none)."""

    def close(self) -> None:
        """Stop a running stream, wait for it (bounded), release everything."""
