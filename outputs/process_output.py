"""An output that streams in a child process, so the window's drawing cannot delay samples.

Tk and matplotlib hold the interpreter lock while they draw; a stream paced
on a thread of the window's process then sends samples late (p95 4-14 ms
against 0.4 ms without a window). :class:`ProcessOutput` runs the real output
(``none``, ``sim`` or ``ros``: :func:`outputs.make_output`) in a child process
started with the "spawn" method (a process with Tk and threads is never
forked) and fed the whole planned trajectory; the child paces it against the
monotonic clock and reports the delivered samples back in batches
(:mod:`outputs.process_child` has the protocol). It presents the
:class:`~outputs.base.Output` interface the callers use:

* ``open(start_q=None)``, ``send(t, q)``, ``measured_q()``: one request to the
  child each, answered with its result (errors raised as in the child:
  SafetyError, InputError, OutputError);
* ``stream(trajectory, on_sample=None, clock=..., sleep=..., token=None)``
  blocks the calling thread while the child streams and calls
  ``on_sample(index, t, q)`` in that thread as the batches arrive (every
  :data:`~outputs.process_child.PROGRESS_S`, in order, every sample once).
  The child paces against its own monotonic clock: ``clock`` and ``sleep``
  cannot be injected (the defaults, and ``time.sleep``, are accepted;
  anything else is refused). The StreamResult is the child's; the child dying
  mid-stream is FAILED within :data:`DEATH_POLL_S`, and the next command
  starts a new child, opened where the robot was last held;
* ``prepare()``, ``stop()``: a counter in shared memory that the child polls
  every :data:`~outputs.process_child.STOP_POLL_S`; ``stop()`` only writes
  it and never waits, and the stream ends before its next sample;
* ``stream_sensing(...)``, as ``stream`` (a touch search on sim): the child reads the wire's
  contact at every sample and stops at the first; ``wire_contact()`` gives that reading
  (the contact and the joints measured with it, in the child) from the sample it was
  read at, as the sim's own ``wire_contact()`` does in the CLI's process;
  ``correct_scene(scene)`` gives the child's collision check the parts as found;
* ``track(config, limits, on_lost)``, ``tracking``: seam tracking armed in the child (the
  sim's SeamCorrection); ``tracking.expect`` names the next program motion, sent with
  its stream; the seam lost comes back with the progress and ``on_lost(step)`` is called
  in the streaming thread; ``seam_view()`` the child's latest reading and step; every
  reading comes back too, to the observer's ``on_seam`` (a recorder's ``/laser/points``
  and ``/seam/offset``) and to ``seam_heard()`` (the window's monitor), dated on the
  stream's clock;
* ``press(force_n, direction, params, on_lost)``, ``pressing``: a contact force armed in
  the child (the sim's ContactCorrection presses every following stream there); the
  contact lost beyond max_mm comes back with the progress and ``on_lost(lost)`` is called
  in the streaming thread; ``contact_view()`` the child's latest ContactView; after a
  stream the seam or the contact lost stopped, ``stop_reason()`` says why;
* ``on_collision(WorldContact)``: the sim's collision detection in the child, as
  ``SimOutput.on_collision`` (a program's stop, :func:`programs.runner.watch_collisions`):
  the child sends the collision at once and delivers nothing more until this side's
  ``stop()`` (the default when None) reaches it, so what the stop switches off first (the
  arc) is off before the deceleration's first sample (bounded: the child stops by itself
  after :data:`~outputs.process_child.COLLISION_WAIT_S`);
* ``status()`` never waits: the child's latest snapshot (sent with every
  answer and progress batch), FAULT once the child has died;
* ``guide(mode, force_n, offset_m, on_sample, token, deadman_s)``: hand guiding run in
  the child (:func:`outputs.hand_guiding.guide`, the one loop the CLI runs
  too) while ``hold_hand(True)`` holds; ``hold_hand(False)`` (the hand lets go)
  and ``stop()`` end the push, and the arm comes to rest by the admittance law.
  With ``deadman_s``, a window's heartbeat (``beat(now_s)``, shared memory as the
  hand flag) older than that lets the hand go as well.
  Blocks the calling thread; ``on_sample(GuideSample, WrenchReading)`` as the
  batches arrive; returns the GuideResult (without its samples);
* ``close()`` closes the real output, then ends the child (bounded: terminate,
  then kill, by its PID).

The child is started by the constructor, so its imports overlap the window's
start-up; it never imports the Robotics Toolbox (about 0.4 s to be ready).
"""

from __future__ import annotations

import multiprocessing
import threading
import time

import numpy as np

from errors import InputError, OutputError
from motion.stopping import StopKind
from outputs.base import OutputState, OutputStatus, StreamResult, StreamStatus, observed_stream
from outputs.process_child import STOP_KINDS, SeamView, serve
from outputs.streaming import precise_sleep

SEAM_KEPT = 20000  # seam readings kept for the window's monitor (monitor.readings keeps as many)
START_TIMEOUT_S = 60.0  # the child's imports and the output's construction, on a loaded machine
REQUEST_TIMEOUT_S = 60.0  # open (sim loads its URDF; ros starts a node and waits for it)
CLOSE_WAIT_S = 2.0  # close() waits this long for the child to close, then terminates it
DEATH_POLL_S = 0.05  # how often a waiting parent checks that the child is alive
ACCEPTED_SLEEPS = (precise_sleep, time.sleep)


class _ChildGone(Exception):
    """The child process ended or stopped answering."""


def _wall_offset_ns() -> int:
    """Wall-clock minus monotonic nanoseconds: a child's monotonic time (the clock both
    processes share) as the recording's wall-clock stamp."""
    return time.time_ns() - time.monotonic_ns()


def _observe(observer, deliveries, readings, wrenches, q_all, qd_all) -> None:
    """The child's progress told to the observer: delivery times (the monotonic clock, shared
    by both processes) as wall-clock nanoseconds, the joints read back, the wrenches read."""
    offset_ns = _wall_offset_ns()
    for index, delivered_at, *stopping in deliveries:
        stamp_ns = offset_ns + int(delivered_at * 1e9)
        if stopping:  # a sample of the stop's deceleration: not one of the plan's
            observer.on_command(None, stopping[1], None, stamp_ns)
        else:
            observer.on_command(index, q_all[index], qd_all[index], stamp_ns)
    for q, qd, effort, stamp_ns, header_ns in readings:
        observer.on_reported(q, qd, effort, stamp_ns, header_ns)
    on_wrench = getattr(observer, "on_wrench", None)
    if on_wrench is not None:
        for force_n, torque_nm, stamp_ns in wrenches:
            on_wrench(force_n, torque_nm, stamp_ns)


class _SpecOnly:
    """A model-to-be: what :meth:`ProcessOutput.for_spec` has until :meth:`attach`."""

    def __init__(self, spec):
        self.spec = spec


class SeamHeard:
    """The seam readings a tracking heard from the child, in order: ``(stamp_ns, reading)``
    (wall clock, the recording's log time), the last :data:`SEAM_KEPT` kept, ``count`` of
    them all. Added to by the streaming thread, read by the window's monitor (a lock held
    for a copy, never longer)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._kept: list[tuple[int, object]] = []
        self.count = 0

    def add(self, stamp_ns: int, reading) -> None:
        with self._lock:
            self._kept.append((stamp_ns, reading))
            self.count += 1
            if len(self._kept) > 2 * SEAM_KEPT:  # trimmed now and then, not at each add
                del self._kept[:-SEAM_KEPT]

    def since(self, count: int) -> list[tuple[int, object]]:
        """The readings after the first ``count`` heard (those still kept)."""
        with self._lock:
            return self._kept[max(len(self._kept) - (self.count - count), 0):]


class _TrackingPort:
    """``output.tracking`` of a ProcessOutput: what the program engine says of its motions
    (:func:`programs.runner.expect_motion`), kept here and sent to the child with the
    stream it names, where the SeamCorrection is."""

    def __init__(self, config, on_lost, request=None):
        self.config, self.on_lost = config, on_lost
        self.latest: SeamView | None = None
        self.heard_readings = SeamHeard()
        self._expected = None  # (id(trajectory), centre, tool) of the next motion
        self._request = request  # (message) -> the child's reply, between streams

    def expect(self, trajectory, centre, tool=None) -> None:
        self._expected = (id(trajectory), None if centre is None else np.asarray(centre),
                          None if tool is None else np.asarray(tool))

    def continuing(self, trajectory):
        return trajectory  # the child moves it (SeamCorrection.continuing), where it streams

    def paused(self):
        """As ``SeamCorrection.paused``, in the child: its state at a pause's rest."""
        return self._request(("track_paused",))

    def resume(self, state, correction, s_m, nominal_pose, q):
        """As ``SeamCorrection.resume``, in the child: the joints on the programmed path."""
        return self._request(("track_resume", state, np.asarray(correction, float),
                              float(s_m), np.asarray(nominal_pose, float),
                              np.asarray(q, float)))

    def take(self, trajectory):
        """(centre, tool) for the stream of ``trajectory`` when it was expected, else None."""
        expected, self._expected = self._expected, None
        if expected is None or expected[0] != id(trajectory):
            return None
        return expected[1], expected[2]

    def heard(self, view: SeamView) -> None:
        self.latest = view
        if view.lost is not None and self.on_lost is not None:
            self.on_lost(view.lost)


class _PressingPort:
    """``output.pressing`` of a ProcessOutput: the contact force armed in the child (its
    set force, direction and bounds, as ``SimOutput.pressing`` has them) and the latest
    ContactView the child sent."""

    def __init__(self, force_n, direction, params, on_lost):
        from motion.contact_force import ContactForceLaw

        law = ContactForceLaw(force_n, direction, 0.01, params)  # checked here, as the sim's
        self.force_n, self.direction, self.params = law.force_n, law.direction, law.params
        self.on_lost = on_lost
        self.latest = None  # outputs.contact_force.ContactView

    def heard(self, view) -> None:
        self.latest = view
        if view.lost is not None and self.on_lost is not None:
            self.on_lost(view.lost)


class ProcessOutput:
    """The output ``name`` for ``model``, run in its own process (see the module docstring)."""

    def __init__(self, name: str, model, **options):
        self.name = name
        self.model = model
        self._spec = model.spec
        self._options = dict(options)
        self._context = multiprocessing.get_context("spawn")
        self._stop_count = self._context.RawValue("q", 0)
        self._stop_kind = self._context.RawValue("b", 0)  # the stream's stop: STOP_KINDS
        self._hand_held = self._context.RawValue("b", 0)  # hand guiding: the hand pushes
        self._beat = self._context.RawValue("d", 0.0)  # the window's last beat (monotonic)
        self._lock = threading.Lock()  # one request at a time on the pipe
        self._status = OutputStatus(OutputState.CLOSED, f"{name} output is closed", None, None,
                                    None)
        self._held: np.ndarray | None = None  # where the robot was last held [rad]
        self._delivered: list[float] = []
        self._contact = None  # a sensing stream's first touch (the child's WireContact)
        self._tracking: _TrackingPort | None = None  # seam tracking armed in the child
        self._seam_last = None  # the last tracking's latest SeamView
        self._heard_last = None  # and its readings (SeamHeard)
        self._pressing: _PressingPort | None = None  # a contact force armed in the child
        self._contact_last = None  # the last contact force's latest ContactView
        self._stop_reason = None  # why the child's correction stopped the last stream
        self._observer = None  # a recorder, told in this process of what the child did
        # The sim's collision detection, called in the streaming thread as the child's
        # collision arrives, while the child waits for the stop (default: stop()).
        self.on_collision = None
        self._process = None
        self._conn = None
        self._ready = False
        self._scene = self._urdf_path = None  # the real output's, from the child's "ready"
        self._start_child()

    @classmethod
    def for_spec(cls, name: str, spec, **options) -> ProcessOutput:
        """Started from the robot file alone, before its model is built (the child needs
        only the spec): the caller then gives it the model with :meth:`attach`."""
        return cls(name, _SpecOnly(spec), **options)

    def attach(self, model) -> None:
        """The model of the spec this output was started for (see :meth:`for_spec`)."""
        if model.spec is not self._spec:
            raise OutputError(f"the {self.name} output was started for another robot file "
                              f"({self._spec.source}, not {model.spec.source})")
        self.model = model

    @property
    def scene(self):
        """The scene the output checks collisions against (None: none), as the child built
        it; waits for the child's start the first time (it starts with the constructor)."""
        self._started()
        return self._scene

    @property
    def urdf_path(self):
        """The URDF the output loads and checks with (None: none), as for ``scene``."""
        self._started()
        return self._urdf_path

    def _started(self) -> None:
        if not self._ready:
            with self._lock:
                try:
                    self._await_ready()
                except _ChildGone as gone:
                    raise OutputError(str(gone)) from None

    @property
    def pid(self) -> int | None:
        """The child's process id (None once closed)."""
        return None if self._process is None else self._process.pid

    @property
    def delivery_times(self) -> np.ndarray:
        """When each sample of the last stream was delivered, on the monotonic clock [s]
        (the system-wide one, the parent's too): for measuring lateness."""
        return np.array(self._delivered)

    # ------------------------------------------------------- public API
    def open(self, start_q=None) -> None:
        with self._lock:
            self._open_locked(start_q)

    def prepare(self) -> int:
        return self._stop_count.value

    def observe(self, observer) -> None:
        """As :meth:`outputs.base.Output.observe`; the observer lives in this process: the
        child sends the delivery times and the joints it read back with its progress."""
        self._observer = observer

    def stop(self, kind: StopKind = StopKind.STOP) -> None:
        """As :meth:`outputs.base.Output.stop`: shared memory, read by the child within
        :data:`~outputs.process_child.STOP_POLL_S`; never waits."""
        if kind is StopKind.STOP or self._stop_kind.value == 0:
            self._stop_kind.value = STOP_KINDS.index(kind) + 1
        self._stop_count.value += 1

    def hold_hand(self, held: bool) -> None:
        """Hand guiding's hold-to-run: the hand pushes while held; a release lets go for the
        rest of that guiding. Shared memory, read by the child every period; never waits."""
        self._hand_held.value = 1 if held else 0

    def beat(self, now_s: float) -> None:
        """The window's heartbeat while Guide is held, at ``now_s`` on the monotonic clock
        (system-wide: the child's too). Shared memory; never waits."""
        self._beat.value = now_s

    def guide(self, mode, force_n, offset_m=(0.0, 0.0, 0.0), on_sample=None,
              token: int | None = None, deadman_s: float | None = None):
        """Hand guiding in the child (see the module docstring): its GuideResult, without the
        samples (``on_sample`` had them). ``deadman_s`` [s]: a beat older than this lets
        the hand go (None: no heartbeat is watched)."""
        if not self._lock.acquire(blocking=False):
            raise OutputError(f"the {self.name} output is streaming a trajectory; stop it "
                              "before guiding")
        token = self.prepare() if token is None else token
        observer = self._observer
        try:
            self._revive()
            self._conn.send(("guide", token, mode, np.asarray(force_n, dtype=float),
                             np.asarray(offset_m, dtype=float), observer is not None,
                             deadman_s))
            while True:
                kind, value = self._receive(None)
                if kind == "result":
                    return value
                if kind == "error":
                    raise value.exception()
                samples, commands, readings, wrenches = value  # "guided": a batch
                if observer is not None:  # the recorder hears of it as of a stream
                    for q, stamp_ns in commands:
                        observer.on_command(None, q, None, stamp_ns)
                    _observe(observer, (), readings, wrenches, None, None)
                if on_sample is not None:
                    for sample, reading in samples:
                        on_sample(sample, reading)
        except (_ChildGone, OSError) as gone:
            self._end_child()
            raise OutputError(f"{gone}; hand guiding stopped") from None
        except BaseException:  # on_sample raised: let go, read to the end, let it propagate
            self.hold_hand(False)
            self.stop()
            self._drain()
            raise
        finally:
            self._lock.release()

    def status(self) -> OutputStatus:
        status, process = self._status, self._process
        if process is not None and status.state is not OutputState.CLOSED and \
                process.exitcode is not None:
            return OutputStatus(OutputState.FAULT, self._gone_text(), status.rate_hz,
                                status.tracking_error_rad, status.last_q)
        return status

    def measured_q(self) -> np.ndarray | None:
        if not self._lock.acquire(blocking=False):  # streaming: the latest snapshot
            return self._last_q()
        try:
            if self._alive() and self._status.state is not OutputState.CLOSED:
                return self._request(("measured",), REQUEST_TIMEOUT_S)
        except (_ChildGone, OutputError):
            pass
        finally:
            self._lock.release()
        return self._last_q()

    def wire_contact(self):
        """The wire's first touch in the running (or last) sensing stream, read in the child
        at the sample it happened (a WireContact with its joints), once the stream has
        delivered that sample; None before (or without a sensing stream)."""
        return self._contact

    def correct_scene(self, scene) -> None:
        """As :meth:`outputs.base.Output.correct_scene`, in the child (between streams)."""
        with self._lock:
            try:
                self._revive()
                self._request(("scene", scene), REQUEST_TIMEOUT_S)
            except _ChildGone as gone:
                raise OutputError(str(gone)) from None

    def search(self, active: bool) -> None:
        """As :meth:`outputs.base.Output.search`, in the child (between streams)."""
        with self._lock:
            try:
                self._revive()
                self._request(("search", bool(active)), REQUEST_TIMEOUT_S)
            except _ChildGone as gone:
                raise OutputError(str(gone)) from None

    @property
    def tracking(self) -> _TrackingPort | None:
        """The seam tracking armed in the child by :meth:`track` (its ``expect`` and
        ``continuing`` said to the child with the next stream), or None."""
        return self._tracking

    @property
    def pressing(self) -> _PressingPort | None:
        """The contact force armed in the child by :meth:`press`, or None."""
        return self._pressing

    def press(self, force_n, direction=None, params=None, on_lost=None):
        """As ``SimOutput.press``, in the child (between streams): the same
        ContactCorrection presses every following stream there; ``on_lost(lost)`` is
        called here, in the streaming thread, when the child's contact was lost beyond
        max_mm (the child keeps going until the stop that follows). None turns it off."""
        port = None if force_n is None else _PressingPort(force_n, direction, params, on_lost)
        with self._lock:
            try:
                self._revive()
                self._request(("press", None if port is None else port.force_n,
                               None if port is None else port.direction,
                               None if port is None else port.params), REQUEST_TIMEOUT_S)
            except _ChildGone as gone:
                raise OutputError(str(gone)) from None
        if self._pressing is not None:
            self._contact_last = self._pressing.latest  # shown on after the run
        self._pressing = port
        return port

    def stop_reason(self) -> str | None:
        """Why the child's correction stopped the last stream (the seam or the contact lost:
        its law's sentence, as a StreamCorrection's ``stop_reason``), or None."""
        return self._stop_reason

    def contact_view(self):
        """The latest contact-force sample from the child (a ContactView; the last contact
        force's after it was turned off), or None."""
        return self._contact_last if self._pressing is None else self._pressing.latest

    def track(self, config, limits=None, on_lost=None):
        """As ``SimOutput.track``, in the child (between streams): the same SeamCorrection
        corrects the expected streams there; ``on_lost(step)`` is called here, in the
        streaming thread, when the child's tracker lost the seam (the child keeps going
        until the stop that follows). None turns tracking off."""
        from motion.seam_tracking import DEFAULT_LIMITS

        with self._lock:
            try:
                self._revive()
                self._request(("track", config, DEFAULT_LIMITS if limits is None else limits),
                              REQUEST_TIMEOUT_S)
            except _ChildGone as gone:
                raise OutputError(str(gone)) from None
        if self._tracking is not None:  # shown on after the run
            self._seam_last, self._heard_last = self._tracking.latest, \
                self._tracking.heard_readings
        self._tracking = None if config is None else _TrackingPort(config, on_lost,
                                                                   self._between_streams)
        if config is not None:
            self._seam_last = self._heard_last = None
        return self._tracking

    def _between_streams(self, message):
        """A request to the child while no stream runs (tracking's pause and resume)."""
        with self._lock:
            try:
                self._revive()
                return self._request(message, REQUEST_TIMEOUT_S)
            except _ChildGone as gone:
                raise OutputError(str(gone)) from None

    def seam_view(self):
        """The latest seam reading and tracker step from the child (a SeamView; the last
        tracking's after it ended), or None."""
        return self._seam_last if self._tracking is None else self._tracking.latest

    def seam_heard(self) -> SeamHeard | None:
        """Every seam reading the current tracking heard from the child (the last
        tracking's after it ended; a new one with each ``track``), or None before any."""
        return self._heard_last if self._tracking is None else self._tracking.heard_readings

    def send(self, time_s: float, q) -> None:
        if not self._lock.acquire(blocking=False):
            raise OutputError(f"the {self.name} output is streaming a trajectory; stop it "
                              "before sending single samples")
        try:
            self._revive()
            q = np.asarray(q, dtype=float)
            self._request(("send", float(time_s), q), REQUEST_TIMEOUT_S)
            if self._observer is not None:
                self._observer.on_command(None, q, None)
        except _ChildGone as gone:
            raise OutputError(str(gone)) from None
        finally:
            self._lock.release()

    def stream(self, trajectory, on_sample=None, clock=time.monotonic, sleep=precise_sleep,
               token: int | None = None, check_ahead: bool = False) -> StreamResult:
        return self._observed(trajectory, on_sample, clock, sleep, token, check_ahead, False)

    def stream_sensing(self, trajectory, on_sample=None, clock=time.monotonic,
                       sleep=precise_sleep, token: int | None = None,
                       check_ahead: bool = False) -> StreamResult:
        """As :meth:`stream`, the child reading the wire's touch at every sample and stopping
        at the first (a search on sim; :meth:`wire_contact` then gives the reading)."""
        return self._observed(trajectory, on_sample, clock, sleep, token, check_ahead, True)

    def _observed(self, trajectory, on_sample, clock, sleep, token, check_ahead,
                  senses) -> StreamResult:
        observer = self._observer
        return observed_stream(observer, trajectory, lambda: self._stream(
            trajectory, on_sample, clock, sleep, token, check_ahead, observer, senses))

    def _stream(self, trajectory, on_sample, clock, sleep, token, check_ahead,
                observer, senses=False) -> StreamResult:
        if clock is not time.monotonic or sleep not in ACCEPTED_SLEEPS:
            raise InputError(f"the {self.name} output streams in its own process against the "
                             "monotonic clock; clock and sleep cannot be replaced")
        if not self._lock.acquire(blocking=False):
            raise OutputError(f"the {self.name} output is already streaming a trajectory; "
                              "stop it first")
        token = self.prepare() if token is None else token
        times = np.asarray(trajectory.times, dtype=float)
        q_all = np.asarray(trajectory.q, dtype=float)
        qd_all = np.asarray(trajectory.qd, dtype=float)
        self._delivered, self._contact, self._stop_reason = [], None, None
        touch = None  # (delivery number, WireContact) from the child, until delivered here
        try:
            try:
                self._revive()
            except (OutputError, _ChildGone) as exc:
                return self._failed(str(exc), 0)
            self._stop_kind.value = 0  # this stream's first stop sets it
            try:
                tracked = None if self._tracking is None else \
                    self._tracking.take(trajectory)
                self._conn.send(("stream", token, trajectory, check_ahead,
                                 observer is not None, senses, tracked))
                while True:
                    kind, value = self._receive(None)
                    if kind == "result":
                        self._held = value.last_q
                        return value
                    if kind == "error":
                        return self._failed(value.message, len(self._delivered))
                    if kind == "collision":  # the child holds until a stop: arc off first
                        if self.on_collision is not None:
                            self.on_collision(value)  # a program's stop: the arc, then ours
                        self.stop()  # the hold ends now, whatever the hook did
                        continue
                    deliveries, readings, wrenches, sensed, seam, seams = value  # progress
                    touch = sensed or touch
                    if seams:
                        self._heard(seams, observer)
                    port = self._tracking or self._pressing  # one correction at a time
                    if seam is not None and seam.lost is not None:
                        self._stop_reason = seam.lost.message  # before on_lost's stop
                    if seam is not None and port is not None:
                        port.heard(seam)
                    if touch is not None and len(self._delivered) > touch[0]:
                        self._contact, touch = touch[1], None  # its sample came earlier
                    if observer is not None:
                        _observe(observer, deliveries, readings, wrenches, q_all, qd_all)
                    for index, delivered_at, *stopping in deliveries:
                        self._delivered.append(delivered_at)
                        if touch is not None and len(self._delivered) > touch[0]:
                            self._contact, touch = touch[1], None  # read at this sample
                        if on_sample is not None:  # a stopping sample carries its own (t, q)
                            t, q = stopping if stopping else (float(times[index]),
                                                              q_all[index])
                            on_sample(index, t, q)
            except (_ChildGone, OSError) as gone:
                self._end_child()
                sent = len(self._delivered)
                self._held = q_all[sent - 1] if sent else self._held
                return self._failed(f"{gone}; the stream stopped after {sent} of "
                                    f"{len(times)} samples", sent)
            except BaseException:  # on_sample raised: stop the child, then let it propagate
                self.stop()
                self._drain()
                raise
        finally:
            self._lock.release()

    def _heard(self, seams, observer) -> None:
        """The child's seam readings, each dated once (its monotonic time taken as wall
        clock), to the tracking's :class:`SeamHeard` and to an observer that records them."""
        offset_ns = _wall_offset_ns()
        on_seam = getattr(observer, "on_seam", None)
        heard = None if self._tracking is None else self._tracking.heard_readings
        for reading, taken_at in seams:
            stamp_ns = offset_ns + int(taken_at * 1e9)
            if heard is not None:
                heard.add(stamp_ns, reading)
            if on_seam is not None:
                on_seam(reading, stamp_ns)

    def close(self) -> None:
        self.stop()
        acquired = self._lock.acquire(timeout=CLOSE_WAIT_S)
        try:
            if acquired and self._alive() and self._ready:
                try:
                    self._request(("close",), CLOSE_WAIT_S)
                except (_ChildGone, OutputError):
                    pass
        finally:
            self._end_child()
            self._status = OutputStatus(OutputState.CLOSED, f"{self.name} output is closed",
                                        None, None, self._last_q())
            if acquired:
                self._lock.release()

    # -------------------------------------------------------- internals
    def _start_child(self) -> None:
        parent, child = self._context.Pipe()
        self._process = self._context.Process(
            target=serve, args=(child, self.name, self._spec, self._options,
                                (self._stop_count, self._stop_kind, self._hand_held,
                                 self._beat)),
            name=f"{self.name} output", daemon=True)
        self._process.start()
        child.close()  # the child's end lives in the child: its death is an EOF here
        self._conn, self._ready = parent, False

    def _open_locked(self, start_q) -> None:
        if not self._alive():
            self._end_child()
            self._start_child()
            start_q = self._held if start_q is None else start_q
        try:
            self._request(("open", start_q), REQUEST_TIMEOUT_S)
        except _ChildGone as gone:
            self._end_child()
            raise OutputError(str(gone)) from None

    def _revive(self) -> None:
        """A new child, opened where the robot was held, when the last one died."""
        if not self._alive() or self._status.state in (OutputState.CLOSED, OutputState.FAULT):
            self._open_locked(None)

    def _alive(self) -> bool:
        return self._process is not None and self._process.exitcode is None

    def _await_ready(self) -> None:
        """The child's first message: built (its scene and URDF kept), or its error raised."""
        if self._ready:
            return
        kind, value = self._receive(START_TIMEOUT_S)
        if kind == "error":
            self._end_child()
            raise value.exception()
        self._scene, self._urdf_path = value
        self._ready = True

    def _request(self, message, timeout_s: float):
        self._await_ready()
        self._conn.send(message)
        try:
            kind, value = self._receive(timeout_s)
        except _ChildGone:
            # Its late answer would be read as the reply to the next request: a child that
            # does not answer in time is ended, and the next command starts a new one.
            self._end_child()
            raise
        if kind == "error":
            raise value.exception()
        return value

    def _receive(self, timeout_s: float | None):
        """The child's next message (kind, value), its status kept; _ChildGone if it ended."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        conn = self._conn  # close() from another thread may drop it meanwhile
        if conn is None:
            raise _ChildGone(self._gone_text())
        try:
            while not conn.poll(DEATH_POLL_S):
                if not self._alive():
                    raise _ChildGone(self._gone_text())
                if deadline is not None and time.monotonic() > deadline:
                    raise _ChildGone(f"the {self.name} output's process did not answer within "
                                     f"{timeout_s:g} s")
            kind, value, status = conn.recv()
        except (EOFError, OSError):
            raise _ChildGone(self._gone_text()) from None
        if status is not None:
            self._status = status
            if status.last_q is not None:
                self._held = status.last_q
        return kind, value

    def _drain(self) -> None:
        """Read until the stream's result (bounded), so the pipe is ready for the next request."""
        deadline = time.monotonic() + CLOSE_WAIT_S
        try:
            while time.monotonic() < deadline:
                if self._receive(CLOSE_WAIT_S)[0] in ("result", "error"):
                    return
        except _ChildGone:
            pass
        self._end_child()

    def _end_child(self) -> None:
        """Let the child end (bounded), else terminate, then kill it by its PID."""
        process, self._process = self._process, None
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if process is None:
            return
        process.join(CLOSE_WAIT_S if process.exitcode is None else 0)
        for end in (process.terminate, process.kill):
            if process.exitcode is not None:
                break
            end()
            process.join(CLOSE_WAIT_S)
        self._status = OutputStatus(OutputState.FAULT, self._gone_text(process),
                                    self._status.rate_hz,
                                    self._status.tracking_error_rad, self._last_q())

    def _gone_text(self, process=None) -> str:
        process = process or self._process
        code = None if process is None else process.exitcode
        return f"the {self.name} output's process ended unexpectedly (exit code {code})"

    def _failed(self, message: str, sent: int) -> StreamResult:
        return StreamResult(StreamStatus.FAILED, message, sent, self._last_q(), None)

    def _last_q(self) -> np.ndarray | None:
        return None if self._held is None else np.array(self._held)
