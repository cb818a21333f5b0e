"""IK dispatch: every branch of a target from the model's method, and the operator's choice.

Whatever the method (:mod:`kinematics.ik_method`), every returned solution
lies inside the joint ranges (or is flagged outside), counts each
2*pi-equivalent that fits a range as a solution of its own, and reaches the
target to ``ACCURACY_M`` / ``ACCURACY_RAD``. The functions take the model
(:class:`kinematics.model.RobotModel`) as their first argument; the model's
methods of the same names call them.
"""

from __future__ import annotations

import logging

import numba
import numpy as np

from kinematics import analytic, explain, ik_kernels, joint_ranges, redundant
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
        if call is not None:
            q, status = ik_kernels.solve_packed(call[4], target, respect_limits)
            if status == 0:
                return q
    return solution_set_of(model, target, respect_limits).q


def single_call(model):
    """What the single-call path passes (geometry, home as theta, ranges, capacity, and the
    four packed in one array), or None when the model has no closed form for poses."""
    if not model.ik_method.closed_form or model.position_only:
        return None
    call = (model._closed_form.geometry, model.home + model._chain.offset, model._ranges,
            analytic.MAX_ARM_SOLUTIONS * model._generic_equivalents)
    return (*call, analytic.batch.pack_single(call[0], call[2], call[1], call[3]))


def solution_set_of(model, target, respect_limits: bool = True, q_ref=None,
                    branch: int | None = None) -> IKSolutionSet:
    """Every distinct solution with branch labels and in-limit flags (see
    :meth:`RobotModel.ik_all_detailed`)."""
    targets, single = model.as_targets(target)
    if q_ref is not None:
        q_ref = model.check_joints(q_ref, "reference joints")
    if single and model._single_call is not None:
        geometry, home, ranges, capacity, _ = model._single_call
        ref = home if q_ref is None else q_ref + model._chain.offset
        label = -1 if branch is None else int(branch)
        q, labels, within, status = ik_kernels.solve_single(
            geometry, np.ascontiguousarray(targets[0]), ref, label, ranges, respect_limits,
            capacity)
        if status == 0:
            return IKSolutionSet(q, labels, within, np.array(len(q)))
    ref = model.home if q_ref is None else q_ref
    if model.ik_method.closed_form:
        label = -1 if branch is None else int(branch)
        return solution_set(_closed_form(model, targets, ref, respect_limits, label), single)
    if model.ik_method is IKMethod.REDUNDANT:
        q, labels = redundant.solve_batch(model._ik_choice.redundant, model._numeric, targets,
                                          ref, respect_limits)
        theta = q + model._chain.offset
        if branch is not None:  # a path holding its branch of the sweep
            labels = np.where(labels == int(branch), labels, -1)
    else:
        theta, labels = _solve_numeric(model, targets, ref)
    capacity = theta.shape[1] * model._equivalents
    found = ik_kernels.expand_batch(theta, labels, model._ranges, respect_limits, capacity)
    return solution_set(found, single)


def path_set(model, targets, q_start) -> IKSolutionSet:
    """One solution per sample of a path (N, 4, 4) for a 7-joint arm solved over its
    redundancy (:func:`kinematics.redundant.follow_path`): label 0, -1 from the first
    sample without one. A batch of independent targets would pick each sample's nearest
    point of the self-motion to one reference, and a path needs each sample's nearest to the
    previous one."""
    q = redundant.follow_path(model._ik_choice.redundant, model._numeric, targets, q_start)
    present = ~np.isnan(q[:, 0])
    return IKSolutionSet(q[:, None], np.where(present, 0, -1)[:, None], present[:, None],
                         present.astype(np.int64))


def closed_form_set(model, targets, q_ref, respect_limits: bool, label: int) -> IKSolutionSet:
    """The compiled closed form over a batch of world targets, whatever ``ik_method`` says
    (the method's self-check calls it before it is chosen)."""
    return solution_set(_closed_form(model, targets, q_ref, respect_limits, label), False)


def nearest(model, target, q_current=None) -> IKResult:
    """The in-limit solution nearest ``q_current`` (default: home), explained."""
    q_now = model.home if q_current is None else model.check_joints(q_current, "current joints")
    found = verified(model, solution_set_of(model, target, respect_limits=False, q_ref=q_now),
                     target)
    if found.count == 0:
        return explain.no_solution(model, model.as_targets(target)[0])
    distances = model.joint_distance(found.q, q_now)
    solutions = tuple(
        Solution(q=found.q[i], within_limits=bool(found.within[i]),
                 blocked_by=explain.blocking_joints(model, found.q[i]),
                 configuration=explain.configuration_name(model, int(found.labels[i])),
                 distance=float(distances[i]))
        for i in range(found.count)
    )
    valid = [i for i, s in enumerate(solutions) if s.within_limits]
    if not valid:
        return explain.all_blocked(solutions)
    best = min(valid, key=lambda i: solutions[i].distance)
    q_best = solutions[best].q
    manipulability, condition = model.conditioning(q_best)
    nearness = explain.near_singularity(model, q_best, condition)
    status = IKStatus.NEAR_SINGULAR if nearness.near else IKStatus.OK
    message = explain.chosen_message(len(valid), len(solutions), solutions[best].configuration,
                                     nearness)
    return IKResult(status, message, q_best, solutions, best, manipulability, condition,
                    nearness.names)


def nearest_batch(model, targets, q_current=None) -> IKBatchResult:
    """:func:`nearest` for N targets in one kernel call, every step vectorised.

    The same choice, statuses and rule as one call at a time, except that an unreachable
    target's sentence does not say by how many mm (a least-squares search per target).
    """
    q_now = model.home if q_current is None else model.check_joints(q_current, "current joints")
    targets, _ = model.as_targets(targets)
    found = solution_set_of(model, targets, respect_limits=False, q_ref=q_now)
    count, width, n = len(targets), found.q.shape[1], model.n
    present = np.arange(width) < found.counts[:, None]
    present &= _reaches(model, found.q, present, targets)  # the guard of `verified`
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
    totals, in_limits = present.sum(axis=1), within.sum(axis=1)
    outside = (found.q < model.limits[:, 0] - joint_ranges.LIMIT_SLACK_RAD) | \
              (found.q > model.limits[:, 1] + joint_ranges.LIMIT_SLACK_RAD)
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
                         np.array(int(keep.sum())))


def _closed_form(model, targets, q_ref, respect_limits: bool, branch: int):
    """The kernel's (q, labels, within, counts) for a batch of world targets (a leg's points
    become poses: one driver for every class)."""
    if model.position_only:
        poses = np.zeros((len(targets), 4, 4))
        poses[:, :3, 3] = targets
        poses[:, 3, 3] = 1.0
        targets, raw = poses, analytic.MAX_POSITION_SOLUTIONS
    else:
        targets, raw = np.ascontiguousarray(targets), analytic.MAX_ARM_SOLUTIONS
    chunks = 1 if len(targets) < analytic.PARALLEL_FROM else 4 * numba.get_num_threads()
    args = (model._closed_form.geometry, targets, q_ref + model._chain.offset, branch,
            model._ranges, respect_limits)
    result = ik_kernels.solve_batch(*args, raw * model._generic_equivalents, chunks)
    if result[3].min(initial=0) < 0:  # a solution on a one-turn range's limits: its twin too
        result = ik_kernels.solve_batch(*args, raw * model._equivalents, chunks)
    return result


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
