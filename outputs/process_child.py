"""The child side of :class:`outputs.process_output.ProcessOutput`: the real output, served.

The child builds the real output (``make_output(name, model)``) for a light
model made from the robot's spec (:class:`OutputModel`: names, limits,
speeds, home, the spec for the URDF and the collision check), so it never
imports the Robotics Toolbox: it starts in a few tenths of a second, while
the window loads. Only an explicit URDF's FK check needs the toolbox's FK,
built then.

The child asks for a higher scheduling priority (:data:`STREAM_NICE`),
freezes what its imports made out of the garbage collector and collects
nothing while streaming, so that neither other work nor a collection pass
delays a sample. Requests arrive on a pipe, one at a time; each is answered with one message
carrying the output's status (a snapshot). While a trajectory streams, two
threads run beside it: one polls the parent's stop counter (a shared integer,
:data:`STOP_POLL_S`) and stops the output when it changes, the other sends the
delivered samples (index, monotonic time of delivery; a sample of a stop's
deceleration also its time and joints, not the plan's) in batches every
:data:`PROGRESS_S`, so a parent slow to read never holds up the pacing.

A stream that ``senses`` (a touch search, :mod:`programs.touch`) reads the wire's contact
(``output.wire_contact()``, the sim's) after every sample, here where the sim runs: the
first contact stops the stream at once (StopKind.STOP, along its path, as a touch-sense
board stops a robot) and goes to the parent with the progress, numbered by its delivery,
for the engine's sensor to read there.

Messages (tuples, pickled by the pipe): parent -> child ``("open", start_q)``, ``("send",
t, q)``, ``("measured",)``, ``("stream", token, trajectory, check_ahead, observed, senses,
tracked)`` (``tracked``: None, or (centre, tool) of a program motion the engine announced,
``SeamCorrection.expect``; the child then moves it with ``continuing``, and sends every
sample's (t, q) as corrected), ``("track", config, limits)`` (seam tracking armed on the
sim, ``SimOutput.track``, or off with None), ``("track_paused",)`` (seam tracking's state
at a pause's rest, ``SeamCorrection.paused``), ``("track_resume", state, correction, s_m,
nominal_pose, q)`` (it goes on from there after the regain, ``SeamCorrection.resume``: the
reply, the joints on the programmed path), ``("press", force_n, direction, params)`` (a
contact force armed on the sim, ``SimOutput.press``, or off with force_n None),
``("scene", scene)`` (the collision model as touch sensing corrected it:
``Output.correct_scene``), ``("search", active)`` (the next streams are a search's:
``Output.search``), ``("guide", token, mode, force_n, offset_m, observed, deadman_s)``,
``("close",)``; child -> parent ``("ready", (scene, urdf_path), status)`` (what the output
checks collisions against), ``("reply", value, status)``, ``("error", ErrorInfo,
status)``, ``("progress", ([(k, delivered_at_s) or (k, delivered_at_s, t, q), ...], [(q,
qd, effort, stamp_ns), ...], [(force_n, torque_nm, stamp_ns), ...], touch), status)`` (the
second list: the joints the output read back, and the third its force/torque readings when
it has a sensor, only when ``observed``: the parent has a recorder; ``touch``: None, or
(the delivery's number in the stream, from 0, the WireContact) of a sensing stream's first
contact, once; then a SeamView or None: the latest seam reading and tracker step, carrying
the step that lost the seam once, for the parent to take the program's stop; while
pressing a ContactView instead, the contact lost beyond max_mm carried once the same way;
then ``[(SeamReading, taken_at_s), ...]``: every seam reading since the last batch, at
most :data:`SEAM_PER_FLUSH` (the rest follow), the monotonic time it was taken, for the
parent's recorder and monitor) and, ending a stream, ``("result", StreamResult, status)``;
and ``("collision", WorldContact, None)`` when the sim's collision detection hit something
(``SimOutput.on_collision``): the stream delivers nothing more until the parent's stop
arrives (the program's, its arc off first), at most :data:`COLLISION_WAIT_S`, then stops
(StopKind.STOP).

Hand guiding (``"guide"``) runs :func:`outputs.hand_guiding.guide` here, where
the simulation is, paced in real time: the simulated hand pushes with
``force_n`` while the parent's shared hand flag is set, no stop has come
since ``token`` and (with ``deadman_s``) the window's shared heartbeat is no older than
``deadman_s``; once one of them ends, the hand has let go for good and the
admittance law brings the arm to rest. The samples go back in batches,
``("guided", ([(GuideSample, WrenchReading), ...], commands, readings,
wrenches), status)``, every :data:`PROGRESS_S` (the last three, for the
parent's recorder when ``observed``: ``[(q, stamp_ns), ...]`` the samples sent,
the joints read back and the force/torque readings, as a stream's progress
has them), and the end as ``("result", GuideResult without its
samples, status)``.
"""

from __future__ import annotations

import gc
import os
import threading
import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from motion.stopping import StopKind

STOP_POLL_S = 0.002
# Seam readings sent per progress batch at most (a reading is a few hundred bytes: its
# profile); those beyond go with the next batches, none lost (a reading a sample: two a
# batch at 100 Hz, more only when the sender fell behind).
SEAM_PER_FLUSH = 64
# The stop kinds by their number in the shared byte (0: none yet this stream).
STOP_KINDS = (StopKind.PAUSE, StopKind.STOP)
PROGRESS_S = 0.02
# A collision the sim detected waits this long at most for the parent's stop (the program's:
# the arc off first), then stops by itself: a parent gone or stuck never holds it longer.
COLLISION_WAIT_S = 0.25
# The child asks for a higher scheduling priority (a lower nice value), as a servo loop
# would, so that other work on a busy machine delays its samples less; without the
# privilege (an ordinary user) it keeps the normal priority.
STREAM_NICE = -10


@dataclass(frozen=True)
class ErrorInfo:
    """An exception raised in the child, as data (SafetyError's arguments do not pickle)."""

    kind: str  # "safety", "input" or "output"
    message: str
    reason: str | None = None  # GateReason value, for "safety"
    index: int | None = None

    @classmethod
    def of(cls, exc: BaseException) -> ErrorInfo:
        from errors import InputError
        from outputs.safety_gate import SafetyError

        if isinstance(exc, SafetyError):
            return cls("safety", str(exc), exc.reason.value, exc.index)
        if isinstance(exc, InputError):
            return cls("input", str(exc))
        from errors import OutputError

        if isinstance(exc, OutputError):
            return cls("output", str(exc))
        return cls("output", f"the output process failed ({exc.__class__.__name__}: {exc})")

    def exception(self) -> Exception:
        from errors import InputError, OutputError
        from outputs.safety_gate import GateReason, SafetyError

        if self.kind == "safety":
            return SafetyError(GateReason(self.reason), self.message, self.index)
        if self.kind == "input":
            return InputError(self.message)
        return OutputError(self.message)


@dataclass(frozen=True)
class SeamView:
    """The child's latest seam reading and its tracker's step then (for the window's
    Sensor tab; ``outputs.process_child`` sends one per progress batch at most)."""

    reading: object  # outputs.seam_sensor.SeamReading
    step: object  # motion.seam_tracking.TrackStep (its correction: world [m])
    lost: object = None  # the TrackStep that lost the seam, once


class OutputModel:
    """What the outputs read of a robot model, from its spec alone (SI units)."""

    def __init__(self, spec):
        self.spec = spec
        self.name = spec.name
        self.kind = spec.kind
        self.n = spec.n
        self.joint_names = tuple(j.name for j in spec.joints)
        self.limits = np.array([[j.lower, j.upper] for j in spec.joints])
        self.max_speed = np.array([j.max_speed for j in spec.joints])
        self.max_accel = np.array([j.max_accel for j in spec.joints])
        self.max_decel = np.array([j.max_decel for j in spec.joints])
        self.home = spec.home.copy()

    @cached_property
    def full(self):
        """The whole model (hand guiding's Jacobian; an explicit URDF's FK check), built the
        first time it is needed."""
        from robot_model import RobotModel

        return RobotModel(self.spec, toolbox=False)  # numpy FK: the child never loads the toolbox

    def fk(self, q) -> np.ndarray:
        """World -> TCP (an explicit URDF's check only: builds the model once)."""
        return self.full.fk(q)

    def __getattr__(self, name: str):
        """The rest (the Jacobian, IK: seam tracking's correction) from the whole model."""
        if name.startswith("_") or name in ("spec", "full"):
            raise AttributeError(name)
        return getattr(self.full, name)


def serve(conn, name: str, spec, options: dict, stops) -> None:
    """The child process's main: build the output, then answer requests until closed.
    ``stops``: the parent's shared stop counter, stop kind, hand flag and the window's
    last beat (hand guiding's heartbeat)."""
    from outputs import make_output

    try:
        os.nice(STREAM_NICE)
    except OSError:
        pass
    model = OutputModel(spec)
    try:
        output = make_output(name, model, **options)
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises it
        conn.send(("error", ErrorInfo.of(exc), None))
        return
    # A full garbage collection walks every object the imports made (tens of ms): keep
    # those out of it for good, and collect nothing while a stream runs (see _stream).
    gc.collect()
    gc.freeze()
    try:
        conn.send(("ready", (output.scene, output.urdf_path), output.status()))
        while True:
            request = conn.recv()
            if request[0] == "close":
                output.close()
                conn.send(("reply", None, output.status()))
                return
            try:
                kind, value = _answer(conn, output, model, stops, request)
            except Exception as exc:  # noqa: BLE001 - becomes the parent's exception
                conn.send(("error", ErrorInfo.of(exc), output.status()))
                continue
            conn.send((kind, value, output.status()))
            if request[0] == "open":  # answered: the caller goes on while this loads
                try:
                    output.prepare_checks()
                except Exception:  # noqa: BLE001 - the first motion loads it, and says why
                    pass
    except (EOFError, OSError):  # the parent is gone (a stream it fed has stopped by now)
        return
    finally:
        output.close()


def _answer(conn, output, model, stops, request):
    kind = request[0]
    if kind == "open":
        output.open(start_q=request[1])
        return "reply", None
    if kind == "send":
        output.send(request[1], request[2])
        return "reply", None
    if kind == "measured":
        return "reply", output.measured_q()
    if kind == "stream":
        return "result", _stream(conn, output, stops, *request[1:7])
    if kind == "track":
        _track(output, request[1], request[2])
        return "reply", None
    if kind == "track_paused":  # seam tracking's state at a pause, for its resume
        tracking = getattr(output, "tracking", None)
        return "reply", None if tracking is None else tracking.paused()
    if kind == "track_resume":
        tracking = getattr(output, "tracking", None)
        if tracking is None:
            from errors import InputError

            raise InputError("seam tracking is not armed: nothing to go on from")
        return "reply", tracking.resume(*request[1:6])
    if kind == "press":
        _press(output, *request[1:4])
        return "reply", None
    if kind == "guide":
        return "result", _guide(conn, output, model, stops, *request[1:7])
    if kind == "scene":
        output.correct_scene(request[1])
        return "reply", None
    if kind == "search":
        output.search(request[1])
        return "reply", None
    raise ValueError(f"unknown request {kind!r}")


class _Readings:
    """The child's observer: keeps the joints the output reads back, for the parent's
    recorder (a stream's samples delivered go back anyway, with their times; hand
    guiding's samples, sent one by one, are kept in ``commands``)."""

    def __init__(self, joints: bool = True):
        self.joints = joints  # False: only the seam readings are kept (no recorder there)
        self.readings = []
        self.wrenches = []
        self.commands = []
        self.seams = []  # (SeamReading, monotonic time taken [s]): every one, in order

    def on_reported(self, q, qd=None, effort=None, stamp_ns=None, header_ns=None) -> None:
        if self.joints:
            self.readings.append((q, qd, effort,
                                  time.time_ns() if stamp_ns is None else stamp_ns, header_ns))

    def on_wrench(self, force_n, torque_nm, stamp_ns=None) -> None:
        if self.joints:
            self.wrenches.append((force_n, torque_nm,
                                  time.time_ns() if stamp_ns is None else stamp_ns))

    def on_seam(self, reading, stamp_ns=None) -> None:
        # on the stream's clock, as the deliveries: the parent dates both alike
        self.seams.append((reading, time.monotonic()))

    def on_plan(self, trajectory) -> None:
        pass

    def on_command(self, index, q, qd=None, stamp_ns=None) -> None:
        if index is None:  # a single sample (hand guiding's); a stream's go back anyway
            self.commands.append((np.array(q), time.time_ns() if stamp_ns is None
                                  else stamp_ns))

    def on_event(self, level, text, kind="message", fields=None, stamp_ns=None) -> None:
        pass


def _track(output, config, limits) -> None:
    """Seam tracking armed (``config`` a SensorConfig) or off (None) on the real output; the
    seam lost is kept on the correction (``lost``) and sent with the progress (_stream),
    for the parent's engine to take the program's stop (arc off, then the stop)."""
    from errors import InputError

    if not hasattr(output, "track"):
        raise InputError(f"the {output.name} output cannot track a seam; allowed on sim")
    if config is None:
        output.track(None)
    else:
        output.track(config, limits, on_lost=lambda step: None)


def _press(output, force_n, direction, params) -> None:
    """A contact force armed (``force_n`` [N] along ``direction``, world) or off (None) on
    the real output; its contact lost is kept on the correction (``lost``) and sent with the
    progress (_stream), for the parent's engine to take the program's stop."""
    from errors import InputError

    if not hasattr(output, "press"):
        if force_n is not None:  # off: nothing to turn off
            raise InputError(f"the {output.name} output cannot press with a force; allowed "
                             "on sim")
    elif force_n is None:
        output.press(None)
    else:
        output.press(force_n, direction, params, on_lost=lambda lost: None)


def _stream(conn, output, stops, token: int, trajectory, check_ahead: bool,
            observed: bool, senses: bool = False, tracked=None):
    """Stream with a stop watcher and a progress sender beside it; the StreamResult.
    ``stops``: the parent's shared stop counter, stop kind (:data:`STOP_KINDS`) and hand
    flag; ``senses``: the wire's touch read at every sample (see the module docstring)."""
    from errors import InputError

    if senses and not hasattr(output, "wire_contact"):
        raise InputError(f"the {output.name} output cannot sense the wire's touch; allowed "
                         "a sensing stream on sim")
    stop_count, stop_kinds = stops[:2]
    done = threading.Event()
    delivered = []  # (index, monotonic time); appended by the stream, taken by the sender
    touch = []  # a sensing stream's first contact, (delivery number, WireContact), until sent
    sensed = threading.Event()  # it was found (sent or not): sensing is over
    tracking = getattr(output, "tracking", None)
    readings = _Readings(joints=observed)  # the seam's readings go back whenever tracking
    output.observe(readings if observed or tracking is not None else None)
    child_token = output.prepare()
    if tracking is not None and tracked is not None:  # a program's motion: tracked here
        tracking.expect(trajectory, *tracked)
        trajectory = tracking.continuing(trajectory)
    pressing = getattr(output, "pressing", None)  # a contact force: every stream pressed
    # the latest SeamView (or ContactView), until sent
    seam = [] if tracking is not None or pressing is not None else None

    sending = _LockedSend(conn)  # the progress sender's and a collision's, one at a time

    def collided(collision):
        """The sim's collision detection, in the streaming thread before the next sample:
        the parent hears of it at once and its stop (the program's: the arc off first, then
        the output's stop) is awaited here, so the deceleration follows the arc's end."""
        seen = stop_count.value
        try:
            sending.send(("collision", collision, None))
        except OSError:
            pass
        deadline = time.monotonic() + COLLISION_WAIT_S
        while stop_count.value == seen and time.monotonic() < deadline:
            time.sleep(STOP_POLL_S / 4)
        output.stop(StopKind.STOP)

    def watch_stop():  # every stop the parent asks for (a stop after a pause outranks it)
        seen = token
        while not done.is_set():
            if stop_count.value != seen:
                seen = stop_count.value
                output.stop(stop_kind())
            time.sleep(STOP_POLL_S)

    def stop_kind() -> StopKind:
        return STOP_KINDS[stop_kinds.value - 1] if stop_kinds.value else StopKind.STOP

    def send_progress():
        taken = (0, 0, 0, 0)
        try:
            while not done.wait(PROGRESS_S):
                taken = _flush(sending, output, delivered, readings, taken, touch, seam)
            while True:  # the rest, the seam readings in batches of SEAM_PER_FLUSH
                last, taken = taken, _flush(sending, output, delivered, readings, taken,
                                            touch, seam)
                if taken == last and taken[3] == len(readings.seams):
                    break
        except OSError:  # the parent is gone: nobody to move the robot for
            output.stop()

    plan_times = trajectory.times
    # its samples as corrected: a tracked stream's, every pressed one's
    corrected = (tracking is not None and tracked is not None) or pressing is not None
    lost_sent = [False]

    def show_contact():  # the contact now, bounded (the latest only), the loss sent once
        lost = None if lost_sent[0] else pressing.lost
        lost_sent[0] = lost_sent[0] or lost is not None
        if not seam or seam[-1].lost is None:
            seam[:] = [pressing.view(output.wrench(), lost)]

    def on_sample(index, t, q):
        if pressing is not None:
            show_contact()
        if tracking is not None and tracking.log:  # the latest reading and step, bounded
            view = SeamView(tracking.readings[-1] if tracking.readings else None,
                            tracking.log[-1][1], None)
            if tracking.lost is not None and not lost_sent[0]:
                lost_sent[0] = True
                view = SeamView(view.reading, view.step, tracking.lost)
            if not seam or seam[-1].lost is None:
                seam[:] = [view]
        # the base passes a plan sample with the plan's own time
        if t == plan_times[index] and not corrected:
            delivered.append((index, time.monotonic()))
        else:  # a stop's or a tracked stream's sample: the parent gets its time and joints
            delivered.append((index, time.monotonic(), t, np.array(q)))
        if senses and not sensed.is_set():
            contact = output.wire_contact()
            if contact is not None:
                sensed.set()
                touch.append((len(delivered) - 1, contact))
                output.stop(StopKind.STOP)  # from the next sample: the controlled stop

    threads = [threading.Thread(target=watch_stop, daemon=True),
               threading.Thread(target=send_progress, daemon=True)]
    if stop_count.value != token:  # stopped between the operator's press and now
        output.stop(stop_kind())
    watching = hasattr(output, "on_collision")
    if watching:
        output.on_collision = collided
    for thread in threads:
        thread.start()
    gc.disable()  # a collection pass would delay a sample; the stream makes little garbage
    try:
        result = output.stream(trajectory, on_sample=on_sample, token=child_token,
                               check_ahead=check_ahead)
        if pressing is not None:  # released at rest: said after the last sample
            show_contact()
        return result
    finally:
        gc.enable()
        done.set()
        for thread in threads:
            thread.join()
        output.observe(None)
        if watching:
            output.on_collision = None


def _guide(conn, output, model, stops, token: int, mode, force_n, offset_m,
           observed: bool, deadman_s: float | None = None):
    """Hand guiding where the simulation runs (see the module docstring): the GuideResult
    without its samples (they went back in batches)."""
    import dataclasses

    from outputs.hand_guiding import MAX_SECONDS, guide

    stop_count, _kinds, hand_held, beat = stops
    force = np.asarray(force_n, dtype=float)
    let_go = [False]

    def stalled() -> bool:  # the window stopped beating: a release it could not send
        return deadman_s is not None and time.monotonic() - beat.value > deadman_s

    def hand(_t):
        if let_go[0] or not hand_held.value or stop_count.value != token or stalled():
            let_go[0] = True  # a hand that let go does not push again in this guiding
            return None
        return force

    batch, sent_at = [], [time.monotonic()]
    seen = _Readings()
    taken = [0, 0, 0]

    def send_batch() -> None:
        counts = len(seen.commands), len(seen.readings), len(seen.wrenches)
        conn.send(("guided", (list(batch), seen.commands[taken[0]:counts[0]],
                              seen.readings[taken[1]:counts[1]],
                              seen.wrenches[taken[2]:counts[2]]), output.status()))
        batch.clear()
        taken[:] = counts

    def on_sample(sample) -> None:
        batch.append((sample, output.wrench()))
        now = time.monotonic()
        if now - sent_at[0] >= PROGRESS_S:
            send_batch()
            sent_at[0] = now

    output.observe(seen if observed else None)
    try:
        result = guide(output, model.full, mode, hand, MAX_SECONDS, on_sample=on_sample,
                       paced=True, offset_m=offset_m)
    finally:
        output.observe(None)
    if batch or len(seen.commands) > taken[0]:
        send_batch()
    return dataclasses.replace(result, samples=())


class _LockedSend:
    """A pipe's ``send`` for two threads (the progress sender, a collision's streaming
    thread): one message at a time."""

    def __init__(self, conn):
        self._conn, self._lock = conn, threading.Lock()

    def send(self, message) -> None:
        with self._lock:
            self._conn.send(message)


def _flush(conn, output, delivered, readings: _Readings, taken: tuple[int, int, int, int],
           touch=None, seam=None) -> tuple[int, int, int, int]:
    """The deliveries, readings and wrenches since ``taken``, the touch not yet sent
    (taken from ``touch``: sent once; its delivery is in this batch or an earlier one),
    the latest seam view (taken from ``seam``) and the seam readings since ``taken``, at
    most :data:`SEAM_PER_FLUSH` (the rest with the next batch)."""
    count, read, sensed = len(delivered), len(readings.readings), len(readings.wrenches)
    seams = min(len(readings.seams), taken[3] + SEAM_PER_FLUSH)
    if (count, read, sensed, seams) != taken or touch or seam:
        found = touch.pop() if touch else None
        view = seam.pop() if seam else None
        conn.send(("progress", (delivered[taken[0]:count], readings.readings[taken[1]:read],
                                readings.wrenches[taken[2]:sensed], found, view,
                                readings.seams[taken[3]:seams]), output.status()))
    return count, read, sensed, seams
