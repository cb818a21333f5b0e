"""IK dispatch: every branch of a target from the model's method, and the operator's choice.

Whatever the method (:mod:`kinematics.ik_method`), every returned solution
lies inside the joint ranges (or is flagged outside), counts each
2*pi-equivalent that fits a range as a solution of its own, and reaches the
target to ``ACCURACY_M`` / ``ACCURACY_RAD``. A listing holds at most
:data:`~kinematics.range_rules.MAX_LISTED_SOLUTIONS` solutions of a pose, each
configuration's equivalent nearest the reference first, and counts the rest
(``left_out``); the nearest solution is chosen over every equivalent, listed or not.
The functions take the model (:class:`kinematics.model.RobotModel`) as their first
argument; the model's methods of the same names call them.

The compiled kernels (:mod:`kinematics.ik_kernels`, and numba with them) are imported at
the first call that needs them, not with this module; a model loaded with ``ik_in_c`` runs
its closed form in the robot's C export instead (:mod:`kinematics.c_export.library`): the
same solutions, labels and order, with neither numba nor llvmlite in the process.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from kinematics import analytic, explain, range_rules
from kinematics.ik_method import ACCURACY_M, ACCURACY_RAD, IKMethod
from kinematics.ik_result import (
    IKBatchResult,
    IKResult,
    IKSolutionSet,
    IKStatus,
    Solution,
    solution_set,
)

log = logging.getLogger(__name__)


_POSE = (4, 4)
_FLOAT = np.dtype(np.float64)


def all_solutions(model, target, respect_limits: bool = True) -> np.ndarray:
    """Every distinct solution (:meth:`RobotModel.ik_all`). One (4, 4) float pose on a
    closed form takes the single-call path: one compiled call that checks the pose's
    entries, solves, and expands into the ranges, so that no NumPy call runs around it
    (bench/ik_bench.py); anything else, or a status that asks for it, the general path."""
    if (type(target) is np.ndarray and target.shape == _POSE and target.dtype == _FLOAT
            and target.flags.c_contiguous):
        call = model._single_call
        if call is not None and call[4] is not None:
            from kinematics import ik_kernels

            q, status = ik_kernels.solve_packed(call[4], target, respect_limits)
            if status == 0:
                return q
    return solution_set_of(model, target, respect_limits).q


def single_call(model):
    """What the single-call path passes (geometry, home as theta, ranges, capacity, and the
    four packed in one array for the numba kernel, None through the C library), or None
    when the model has no closed form for poses."""
    if not model.ik_method.closed_form or model.position_only:
        return None
    call = (model._closed_form.geometry, model.home + model._chain.offset, model._ranges,
            _capacity(model, analytic.MAX_ARM_SOLUTIONS, generic=True))
    if model._c_library is not None:
        return (*call, None)
    return (*call, analytic.batch.pack_single(call[0], call[2], call[1], call[3]))


def _capacity(model, solutions: int, generic: bool = False) -> int:
    """Rows for every equivalent of ``solutions`` solutions (``generic``: of a solution on
    no limit of a one-turn range), at most the listing's cap."""
    bound = model._generic_equivalents if generic else model._equivalents
    return min(solutions * bound, range_rules.MAX_LISTED_SOLUTIONS)


def solution_set_of(model, target, respect_limits: bool = True, q_ref=None,
                    branch: int | None = None, nearest_only: bool = False) -> IKSolutionSet:
    """Every distinct solution with branch labels and in-limit flags (see
    :meth:`RobotModel.ik_all_detailed`). ``nearest_only``: one row per configuration, its
    equivalent nearest ``q_ref`` (the others counted in ``left_out``), for a batch's choice."""
    targets, single = model.as_targets(target)
    if q_ref is not None:
        q_ref = model.check_joints(q_ref, "reference joints")
    if single and model._single_call is not None and not nearest_only:
        geometry, home, ranges, capacity, _ = model._single_call
        ref = home if q_ref is None else q_ref + model._chain.offset
        label = -1 if branch is None else int(branch)
        args = (geometry, np.ascontiguousarray(targets[0]), ref, label, ranges, respect_limits)
        joints_ref = model.home if q_ref is None else q_ref
        q, labels, within, status, left_out = _solve_single(model, args, joints_ref, capacity)
        full = _capacity(model, analytic.MAX_ARM_SOLUTIONS)
        if status == 0 and left_out.any() and capacity < full:  # twins on one-turn limits
            q, labels, within, status, left_out = _solve_single(model, args, joints_ref, full)
        if status == 0:
            return IKSolutionSet(q, labels, within, np.array(len(q)), left_out)
    ref = model.home if q_ref is None else q_ref
    if model.ik_method.closed_form:
        label = -1 if branch is None else int(branch)
        return solution_set(_closed_form(model, targets, ref, respect_limits, label,
                                         nearest_only), single)
    from kinematics import ik_kernels, redundant  # numba: numeric and redundant robots

    if model.ik_method is IKMethod.REDUNDANT:
        q, labels = redundant.solve_batch(model._ik_choice.redundant, model._numeric, targets,
                                          ref, respect_limits)
        theta = q + model._chain.offset
        if branch is not None:  # a path holding its branch of the sweep
            labels = np.where(labels == int(branch), labels, -1)
    else:
        theta, labels = _solve_numeric(model, targets, ref)
    capacity = theta.shape[1] if nearest_only else _capacity(model, theta.shape[1])
    found = ik_kernels.expand_batch(theta, labels, ref + model._chain.offset, model._ranges,
                                    respect_limits, capacity)
    return solution_set(found, single)


def path_set(model, targets, q_start) -> IKSolutionSet:
    """One solution per sample of a path (N, 4, 4) for a 7-joint arm solved over its
    redundancy (:func:`kinematics.redundant.follow_path`): label 0, -1 from the first
    sample without one. A batch of independent targets would pick each sample's nearest
    point of the self-motion to one reference, and a path needs each sample's nearest to the
    previous one."""
    from kinematics import redundant

    q = redundant.follow_path(model._ik_choice.redundant, model._numeric, targets, q_start)
    present = ~np.isnan(q[:, 0])
    return IKSolutionSet(q[:, None], np.where(present, 0, -1)[:, None], present[:, None],
                         present.astype(np.int64), np.zeros((len(q), 2), np.int64))


def closed_form_set(model, targets, q_ref, respect_limits: bool, label: int) -> IKSolutionSet:
    """The compiled closed form over a batch of world targets, whatever ``ik_method`` says
    (the method's self-check calls it before it is chosen)."""
    return solution_set(_closed_form(model, targets, q_ref, respect_limits, label), False)


def nearest(model, target, q_current=None) -> IKResult:
    """The in-limit solution nearest ``q_current`` (default: home), explained. The listing
    holds every configuration's equivalent nearest ``q_current``, so the choice is the
    nearest over all equivalents even when the cap left some out."""
    q_now = model.home if q_current is None else model.check_joints(q_current, "current joints")
    found = verified(model, solution_set_of(model, target, respect_limits=False, q_ref=q_now),
                     target)
    if found.count == 0:
        return explain.no_solution(model, model.as_targets(target)[0])
    distances = model.joint_distance(found.q, q_now)
    slack = range_rules.LIMIT_SLACK_RAD
    outside = (found.q < model.limits[:, 0] - slack) | (found.q > model.limits[:, 1] + slack)
    # Up to MAX_LISTED_SOLUTIONS records: plain Python values, each name computed once.
    names = np.array(model.joint_names, dtype=object)
    blocked = [tuple(names[row]) if bad else () for row, bad in
               zip(outside, outside.any(axis=1).tolist(), strict=True)]
    labels = found.labels.tolist()
    configurations = {label: explain.configuration_name(model, label) for label in set(labels)}
    solutions = tuple(
        Solution(q=q_row, within_limits=inside, blocked_by=blockers,
                 configuration=configurations[label], distance=distance)
        for q_row, inside, blockers, label, distance in zip(
            found.q, found.within.tolist(), blocked, labels, distances.tolist(), strict=True)
    )
    not_listed = found.not_listed
    total = found.count + not_listed
    valid = np.flatnonzero(found.within)
    if len(valid) == 0:
        blockers = {name for s in solutions for name in s.blocked_by}
        return dataclasses.replace(explain.all_blocked(solutions),
                                   message=explain.blocked_message(total, blockers),
                                   not_listed=not_listed)
    best = int(valid[np.argmin(distances[valid])])
    q_best = solutions[best].q
    manipulability, condition = model.conditioning(q_best)
    nearness = explain.near_singularity(model, q_best, condition)
    status = IKStatus.NEAR_SINGULAR if nearness.near else IKStatus.OK
    message = explain.chosen_message(len(valid) + int(found.left_out[0]), total,
                                     solutions[best].configuration, nearness)
    if not_listed:
        message += (f" {found.count} are listed, each configuration's nearest first; "
                    f"{not_listed} more are not.")
    return IKResult(status, message, q_best, solutions, best, manipulability, condition,
                    nearness.names, not_listed)


def nearest_batch(model, targets, q_current=None) -> IKBatchResult:
    """:func:`nearest` for N targets in one kernel call, every step vectorised.

    The same choice, statuses and rule as one call at a time, except that an unreachable
    target's sentence does not say by how many mm (a least-squares search per target).
    """
    q_now = model.home if q_current is None else model.check_joints(q_current, "current joints")
    targets, _ = model.as_targets(targets)
    found = solution_set_of(model, targets, respect_limits=False, q_ref=q_now, nearest_only=True)
    count, width, n = len(targets), found.q.shape[1], model.n
    listed = np.arange(width) < found.counts[:, None]
    present = listed & _reaches(model, found.q, listed, targets)  # the guard of `verified`
    within = present & found.within
    distance = np.where(within, model.joint_distance(found.q, q_now), np.inf)
    best = np.argmin(distance, axis=1)
    solved = within.any(axis=1)
    rows = np.flatnonzero(solved)
    q = np.full((count, n), np.nan)
    q[rows] = found.q[rows, best[rows]]
    condition = np.full(count, np.nan)
    near = np.zeros(count, dtype=bool)
    names: list[tuple[str, ...]] = [()] * count
    if len(rows):
        condition[rows] = model.conditioning_batch(q[rows])[1]
        near[rows], chosen_names = explain.near_singularities(model, q[rows], condition[rows])
        for row, row_names in zip(rows, chosen_names, strict=True):
            names[row] = row_names
    # Each configuration that reaches its target counted with all its equivalents (listed or
    # left out); a configuration the guard dropped, not at all.
    kept = _first_of_configuration(found.q, listed) & present
    equivalents = _equivalents(model, found.q)
    totals = np.where(kept, equivalents, 0).sum(axis=1)
    in_limits = np.where(kept & found.within, equivalents, 0).sum(axis=1)
    outside = (found.q < model.limits[:, 0] - range_rules.LIMIT_SLACK_RAD) | \
              (found.q > model.limits[:, 1] + range_rules.LIMIT_SLACK_RAD)
    statuses, messages, configurations = [], [], []
    for k in range(count):
        configuration = ""
        if solved[k]:
            configuration = explain.configuration_name(model, int(found.labels[k, best[k]]))
            nearness = explain.Nearness(names[k], float(condition[k]))
            status = IKStatus.NEAR_SINGULAR if near[k] else IKStatus.OK
            message = explain.chosen_message(int(in_limits[k]), int(totals[k]), configuration,
                                             nearness)
        elif totals[k]:
            blocked = (outside[k] & present[k][:, None]).any(axis=0)
            status = IKStatus.JOINT_LIMITS
            message = explain.blocked_message(int(totals[k]), [
                name for name, hit in zip(model.joint_names, blocked, strict=True) if hit])
        elif model.ik_method.closed_form:
            status = IKStatus.UNREACHABLE
            message = (explain.unreachable_message(None, model.position_only)
                       if model.ik_method.named_singularities
                       else explain.beyond_every_branch_message(model))
        else:
            status, message = IKStatus.NOT_FOUND, explain.not_found_message(model)
        statuses.append(status)
        messages.append(message)
        configurations.append(configuration)
    return IKBatchResult(tuple(statuses), tuple(messages), q, totals, in_limits,
                         tuple(configurations), condition)


def _first_of_configuration(q, listed) -> np.ndarray:
    """(N, m): the listed rows of q (N, m, n) that are the first of their configuration (the
    rest are its 2*pi-equivalents, equal modulo whole turns of each joint)."""
    first = listed.copy()
    for i in range(1, q.shape[1]):
        d = q[:, i:i + 1] - q[:, :i]  # (N, i, n)
        d -= np.round(d * range_rules.TURNS_PER_RAD) * range_rules.TWO_PI
        same = (np.max(np.abs(d), axis=2) < range_rules.DUPLICATE_RAD) & listed[:, :i]
        first[:, i] &= ~same.any(axis=1)
    return first


def _equivalents(model, q) -> np.ndarray:
    """(N, m): how many 2*pi-equivalents each solution q (N, m, n) has in the ranges, as the
    listing counts them (joint_ranges.expand_pose): per joint those in its range, a joint
    with none (a solution outside the limits) taken once at its nearest."""
    slack = range_rules.LIMIT_SLACK_RAD
    low = np.ceil((model.limits[:, 0] - slack - q) * range_rules.TURNS_PER_RAD)
    high = np.floor((model.limits[:, 1] + slack - q) * range_rules.TURNS_PER_RAD)
    per_joint = np.nan_to_num(high - low + 1, nan=1.0)
    return np.prod(np.maximum(per_joint, 1), axis=2).astype(np.int64)


def _reaches(model, q, present, targets) -> np.ndarray:
    """(N, m): which present solutions reach their own target to the accuracy."""
    rows, cols = np.nonzero(present)
    ok = np.zeros(present.shape, dtype=bool)
    if len(rows) == 0:
        return ok
    err_p, err_r = model.pose_errors(q[rows, cols], targets[rows])
    hit = (err_p <= ACCURACY_M) & (err_r <= ACCURACY_RAD)
    if not hit.all():
        log.warning("%s: dropped %d IK solutions that missed the target", model.name,
                    int((~hit).sum()))
    ok[rows, cols] = hit
    return ok


def verified(model, found: IKSolutionSet, target) -> IKSolutionSet:
    """Drop any solution whose FK misses the target (a guard; none is expected)."""
    if found.count == 0:
        return found
    err_p, err_r = model.pose_errors(found.q, target)
    keep = (err_p <= ACCURACY_M) & (err_r <= ACCURACY_RAD)
    if not keep.all():
        log.warning("%s: dropped %d IK solutions that missed the target", model.name,
                    int((~keep).sum()))
    return IKSolutionSet(found.q[keep], found.labels[keep], found.within[keep],
                         np.array(int(keep.sum())), found.left_out)


def _closed_form(model, targets, q_ref, respect_limits: bool, branch: int,
                 nearest_only: bool = False):
    """The kernel's (q, labels, within, counts, left out) for a batch of world targets (a
    leg's points become poses: one driver for every class); ``nearest_only``: one row per
    configuration (see :func:`solution_set_of`)."""
    if model.position_only:
        poses = np.zeros((len(targets), 4, 4))
        poses[:, :3, 3] = targets
        poses[:, 3, 3] = 1.0
        targets, raw = poses, analytic.MAX_POSITION_SOLUTIONS
    else:
        targets, raw = np.ascontiguousarray(targets), analytic.MAX_ARM_SOLUTIONS
    library = model._c_library

    def solve_in_numba(capacity):
        import numba

        from kinematics import ik_kernels

        chunks = 1 if len(targets) < analytic.PARALLEL_FROM else 4 * numba.get_num_threads()
        return ik_kernels.solve_batch(model._closed_form.geometry, targets,
                                      q_ref + model._chain.offset, branch, model._ranges,
                                      respect_limits, capacity, chunks)

    capacity, full = _capacity(model, raw, generic=True), _capacity(model, raw)
    if library is None or (branch != -1 and nearest_only):  # the latter: no caller asks it
        solve = solve_in_numba
        if branch != -1 and not nearest_only:
            # a held branch has one solution a target (with its equivalents): rows for that
            # first, output arrays an eighth the size (filling them was a quarter of a
            # path's IK); a target with more is left out, and all are solved again below
            capacity = _capacity(model, 1, generic=True)
    elif branch == -1:
        def solve(capacity):
            return library.solve_batch(targets, q_ref, respect_limits, capacity)
    else:  # the C lists every branch: a held one is its rows of the whole listing
        held = _rows_of_branch(library.solve_batch(targets, q_ref, respect_limits, full),
                               branch, capacity)
        return solve_in_numba(capacity) if held is None else held
    if nearest_only:
        return solve(raw)
    result = solve(capacity)
    if capacity < full and result[4].any():  # a solution on a one-turn range's limits: its twin
        result = solve(full)
    return result


def _rows_of_branch(found, branch: int, capacity: int):
    """The rows labelled ``branch`` of an every-branch batch (q, labels, within, counts, left
    out) listed at the full capacity, as the one-branch call answers (tests/test_lean_window.py):
    in the listing's order, padded as it pads (NaN, -1, False), ``capacity`` columns wide
    unless a target's branch has more solutions (that call leaves them out, and the caller
    asks again at the full capacity: the listing's width). None when the listing left any
    solution out (its cap): which of the branch's a capped one-branch call keeps is its own."""
    q, labels, within, _, left_out = found
    if left_out.any():
        return None
    keep = labels == branch
    counts = keep.sum(axis=1)
    width = capacity if counts.max(initial=0) <= capacity else labels.shape[1]
    order = np.argsort(~keep, axis=1, kind="stable")[:, :width]  # the branch's rows first
    kept = np.arange(width) < counts[:, None]
    held_q = np.take_along_axis(q, order[:, :, None], axis=1)
    held_q[~kept] = np.nan
    held_labels = np.where(kept, np.take_along_axis(labels, order, axis=1), -1)
    held_within = kept & np.take_along_axis(within, order, axis=1)
    return held_q, held_labels, held_within, counts.astype(np.int64), left_out


def _solve_single(model, args, joints_ref, capacity: int):
    """One (4, 4) target's (q, labels, within, status, left out) for ``args`` = (geometry,
    target, ref as theta, branch, ranges, respect_limits), ``joints_ref`` the reference as
    joints: the model's C library (every branch; it adds the offsets itself, as the caller
    did for the kernel) or :func:`kinematics.ik_kernels.solve_single`, the same results."""
    _, target, _, branch, _, respect_limits = args
    library = model._c_library
    if library is not None and branch == -1:
        return library.solve_single(target, joints_ref, respect_limits, capacity)
    from kinematics import ik_kernels

    return ik_kernels.solve_single(*args, capacity)


def _solve_numeric(model, targets, q_ref):
    """One solution per world target from the compiled multi-seed search (NaN: none)."""
    theta = np.full((len(targets), 1, model.n), np.nan)
    labels = np.full((len(targets), 1), -1, dtype=np.int64)
    for k, target in enumerate(targets):
        if model.position_only:
            pose = np.eye(4)
            pose[:3, 3] = target
            target = pose
        outcome = model._numeric.solve(target, q_ref)
        if outcome.q is not None:
            theta[k, 0] = outcome.q + model._chain.offset
            labels[k, 0] = 0
    return theta, labels
