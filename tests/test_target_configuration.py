"""conf= on targets and moves: one closed-form IK branch, as RAPID's ConfJ and ConfL on.

A MoveJ to a target with a configuration lands on that branch: checked by the Robotics
Toolbox's fkine of the planned end joints (independent of the closed form under test) and
by the branch recomputed from those joints (programs.configuration.label_at: the IK of
their own FK, the joints matched back). The branch words are hand-checked against where
the shoulder, elbow and wrist centre are (the toolbox's frames) in
test_the_branch_words_say_where_the_shoulder_and_elbow_are.
"""

import numpy as np
import pytest
from robot_files import ur5_joints, write_robot

from programs import configuration
from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.syntax import ProgramError, parse_program
from robot_model import load_robot
from units import pose_from_operator

CELL = parse_cell({}, "cell")
# Two targets reachable on four branches each within the ER50's limits (found by a grid
# search over whole-number poses): A by elbow up or down, B by shoulder front or back.
TARGET_A = (1500.0, 1500.0, 500.0, 180.0, 0.0, 0.0)
TARGET_B = (500.0, -500.0, 250.0, 0.0, 90.0, 0.0)
ON_A = ("front/up/noflip", "front/down/noflip", "front/up/flip", "front/down/flip")
ON_B = ("front/up/noflip", "back/up/noflip", "front/up/flip", "back/up/flip")


def written(pose) -> str:
    return "[" + ", ".join(f"{v:g}" for v in pose) + "]"


def planned(model, text, q_start=None):
    program = resolve(parse_program(text, "p.weld"), "p.weld", model, CELL)
    return plan_program(model, program, model.home if q_start is None else q_start)


def refused(model, text, *fragments):
    with pytest.raises(ProgramError) as caught:
        resolve(parse_program(text, "p.weld"), "p.weld", model, CELL)
    for fragment in fragments:
        assert fragment in str(caught.value), str(caught.value)
    return caught.value


def end_joints(plan):
    assert plan.ok, plan.message
    return plan.motions[-1].trajectory.q[-1]


def on_branch(model, pose, label, q):
    """Every in-limit solution of ``pose`` on branch ``label``, its equivalents included."""
    target = pose_from_operator(pose[:3], pose[3:])
    found = model.ik_all_detailed(target, respect_limits=True, q_ref=q, branch=label)
    return found.q


@pytest.mark.parametrize("pose, conf", [(TARGET_A, c) for c in ON_A] +
                         [(TARGET_B, c) for c in ON_B])
def test_a_movej_to_a_target_with_conf_lands_on_that_branch(er50, pose, conf):
    label = configuration.branches(er50)[conf]
    plan = planned(er50, f"target P = {written(pose)} conf={conf.upper()}\nmovej p=P\n")
    q_end = end_joints(plan)
    # the toolbox's FK of the planned end joints is the target, within 1e-6 mm
    reached = np.asarray(er50.robot.fkine(q_end).A)
    target = pose_from_operator(pose[:3], pose[3:])
    assert np.max(np.abs(reached[:3, 3] - target[:3, 3])) * 1000.0 < 1e-6
    assert np.max(np.abs(reached[:3, :3] - target[:3, :3])) < 1e-9
    assert configuration.label_at(er50, q_end) == label
    # and it is that branch's solution nearest the start, over its 2*pi-equivalents
    candidates = on_branch(er50, pose, label, er50.home)
    distances = er50.joint_distance(candidates, er50.home)
    assert er50.joint_distance(q_end, er50.home) == pytest.approx(distances.min(), abs=1e-9)


def test_conf_on_the_moves_own_pose_and_through_offs_and_a_movec(er50):
    flip = configuration.branches(er50)["front/up/flip"]
    text = (f"movej p={written(TARGET_A)} conf=front/up/flip\n"
            f"target Q = {written(TARGET_A)} conf=front/up/flip\n"
            "movel p=offs(Q, 0, 0, 50)\n"  # offs keeps Q's configuration, as RAPID's Offs
            "movec via=offs(Q, 0, -50, 100) to=offs(Q, 0, -100, 50)\n")
    program = resolve(parse_program(text, "p.weld"), "p.weld", er50, CELL)
    assert [m.conf for m in program.steps] == [flip, flip, flip]
    plan = plan_program(er50, program, er50.home)
    assert configuration.label_at(er50, end_joints(plan)) == flip


def test_a_target_without_conf_takes_the_nearest_solution_as_before(er50):
    q_end = end_joints(planned(er50, f"movej p={written(TARGET_A)}\n"))
    target = pose_from_operator(TARGET_A[:3], TARGET_A[3:])
    every = er50.ik_all_detailed(target, respect_limits=True, q_ref=er50.home).q
    nearest = every[np.argmin(er50.joint_distance(every, er50.home))]
    assert np.allclose(q_end, nearest, atol=1e-9)
    assert resolve(parse_program(f"movej p={written(TARGET_A)}\n", "p.weld"), "p.weld", er50,
                   CELL).steps[0].conf is None


def test_a_branch_with_no_in_limit_solution_names_the_reachable_ones(er50):
    plan = planned(er50, f"target P = {written(TARGET_A)} conf=back/down/noflip\n"
                         "movej p=P\n")
    assert not plan.ok and plan.line == 2
    assert "conf=back/down/noflip" in plan.message
    assert "reachable on conf=" + ", ".join(
        sorted(ON_A, key=lambda c: configuration.branches(er50)[c])) in plan.message


def test_a_movel_ending_on_another_branch_is_refused_naming_both(er50):
    """ConfL: the path is continuous, so it keeps the branch the MoveJ put it on."""
    text = (f"target P = {written(TARGET_A)} conf=front/up/noflip\n"
            "movej p=P\n"
            f"movel p={written(TARGET_A[:2] + (550.0,) + TARGET_A[3:])} "
            "conf=front/down/noflip\n")
    plan = planned(er50, text)
    assert not plan.ok and plan.line == 3
    assert "ends on conf=front/up/noflip, programmed conf=front/down/noflip" in plan.message
    assert len(plan.motions) == 1  # the MoveJ before it planned
    fixed = text.replace("conf=front/down/noflip", "conf=front/up/noflip")
    assert planned(er50, fixed).ok


@pytest.mark.parametrize("text, fragments", [
    ("target P = [1500, 1500, 500, 180, 0, 0] conf=front/up\nmovej p=P\n",
     ("p.weld:2:9", "conf=front/up (the configuration of P, at p.weld:1), 2 words", "have 3")),
    ("movej p=[1500, 1500, 500, 180, 0, 0] conf=Front/Sideways/Noflip\n",
     ("p.weld:1:38", "conf=front/sideways/noflip")),
])
def test_unknown_words_are_refused_naming_the_robots_configurations(er50, text, fragments):
    allowed = ", ".join(configuration.branches(er50))
    refused(er50, text, *fragments, f"allowed conf= one of {allowed} for {er50.name}")


@pytest.mark.parametrize("text, fragments", [
    ("target P = [1500, 0, 500, 180, 0, 0] conf=front-up\n",
     ("p.weld:1:43", "'front-up'", "joined by '/'")),
    ("movej joints=[0, 0, 90, 0, 0, 0] conf=front/up/noflip\n",
     ("p.weld:1:34", "conf= with joints=",)),
    ("target P = [1500, 0, 500, 180, 0, 0] conf=front/up/noflip\nmovel p=P conf=back/up/flip\n",
     ("p.weld:2:11", "conf= on a move to P, which has conf=front/up/noflip (at p.weld:1) already")),
])
def test_a_malformed_or_doubled_conf_is_refused_where_it_is_written(text, fragments):
    with pytest.raises(ProgramError) as caught:
        parse_program(text, "p.weld")
    for fragment in fragments:
        assert fragment in str(caught.value), str(caught.value)


@pytest.fixture(scope="module")
def numeric_arm(tmp_path_factory):
    """A UR5 whose J3 axis is tilted 15 deg: no closed form, numeric IK."""
    joints = ur5_joints()
    joints[1]["alpha_deg"] += 15.0
    path = write_robot(tmp_path_factory.mktemp("tilted"), "tilted_ur5", joints,
                       convention="dh", home_deg=[0, -90, 90, -90, -90, 0])
    return load_robot(path)


@pytest.mark.parametrize("robot", ["numeric_arm", "panda"])
def test_a_robot_without_a_closed_form_refuses_conf(robot, request):
    model = request.getfixturevalue(robot) if robot != "panda" else load_robot("panda")
    assert not model.ik_method.closed_form
    refused(model, "movej p=[400, 0, 400, 180, 0, 0] conf=front/up/noflip\n",
            "p.weld:1:34", f"allowed no conf= on {model.name}", model.ik_method.title)
    # without conf= the same program resolves as it always did
    resolve(parse_program("movej p=[400, 0, 400, 180, 0, 0]\n", "p.weld"), "p.weld", model,
            CELL)


def test_the_legs_two_words_name_its_four_branches(leg):
    tokens = configuration.branches(leg)
    assert set(tokens) == {"normal/forward", "flipped/forward", "normal/back", "flipped/back"}
    assert sorted(tokens.values()) == [0, 1, 2, 3]
    assert configuration.label(leg, "Normal/Back") == tokens["normal/back"]
    assert configuration.label(leg, "front/up/noflip") is None
    foot = leg.fk(leg.home)[:3, 3]
    for token, label in tokens.items():
        found = leg.ik_all_detailed(foot, respect_limits=False, q_ref=leg.home, branch=label)
        assert found.count >= 1, token
        for q in found.q:
            assert np.allclose(np.asarray(leg.robot.fkine(q).t), foot, atol=1e-9)
            assert configuration.label_at(leg, q) == label
            assert configuration.name(leg, label) == token
    # the shipped leg's home bends its knee backwards (J3 < 0): "knee back"
    assert configuration.name(leg, configuration.label_at(leg, leg.home)) == "normal/back"


def test_the_branch_words_say_where_the_shoulder_and_elbow_are(er50):
    """By hand, from the toolbox's frames (MDH: frame i's origin lies on axis i): the
    shoulder is J2's axis point, the elbow J3's, the wrist centre J5's. "front": the wrist
    centre on the same side of the J1 axis as the shoulder (the arm reaching out over its
    220 mm J2 offset), "back": on the other side (reaching over backwards). "up" on a
    front branch: the elbow above the straight line from the shoulder to the wrist centre,
    "down": below it. At TARGET_A the front/up elbow is at z = 763 mm and the front/down
    one at 552 mm, the line there at about 657 mm; at TARGET_B the front shoulder is at
    (108, -192) mm and the back one at (-108, 192) mm, the wrist centre at (281, -500) mm
    for both. (On a back branch the solver's elbow sign is mirrored with the arm, so "up"
    is not above the line there: only front branches are checked for up/down.)"""
    def points(pose, conf):
        label = configuration.branches(er50)[conf]
        q = end_joints(planned(er50, f"movej p={written(pose)} conf={conf}\n"))
        frames = [np.asarray(f.t) for f in er50.robot.fkine_all(q)]
        return frames[2], frames[3], frames[5], label, q

    for conf in ON_A:
        shoulder, elbow, wrist, _, _ = points(TARGET_A, conf)
        out = lambda p: np.hypot(p[0], p[1])  # noqa: E731 - distance from the J1 axis
        share = (out(elbow) - out(shoulder)) / (out(wrist) - out(shoulder))
        line_z = shoulder[2] + share * (wrist[2] - shoulder[2])
        assert (elbow[2] > line_z) == ("/up/" in conf), conf
    for conf in ON_B:
        shoulder, _, wrist, _, q = points(TARGET_B, conf)
        same_side = float(np.dot(shoulder[:2], wrist[:2])) > 0
        assert same_side == conf.startswith("front"), conf
    # noflip and flip: the same arm, the wrist turned over (J4 half a turn, J5 negated)
    _, _, _, _, noflip = points(TARGET_A, "front/up/noflip")
    _, _, _, _, flip = points(TARGET_A, "front/up/flip")
    assert np.allclose(noflip[:3], flip[:3], atol=1e-9)
    assert abs(abs(noflip[3] - flip[3]) - np.pi) < 1e-9
    assert noflip[4] == pytest.approx(-flip[4], abs=1e-9)


def test_joints_at_the_wrist_singularity_are_on_both_wrist_branches(er50):
    """J5 = 0: J4 and J6 aligned, the flip and noflip solutions meet, so a MoveL ending
    there ends on either (the ConfL check asks whether q is on the branch, not which one
    label a solver lists first)."""
    words = configuration.branches(er50)
    singular = np.radians([10.0, 5.0, 120.0, 20.0, 0.0, 30.0])
    turned = np.radians([10.0, 5.0, 120.0, 20.0, 30.0, 30.0])
    assert configuration.on_branch(er50, singular, words["front/up/noflip"])
    assert configuration.on_branch(er50, singular, words["front/up/flip"])
    label = configuration.label_at(er50, turned)
    assert configuration.name(er50, label) in ("front/up/noflip", "front/up/flip")
    other = words["front/up/flip"] if label == words["front/up/noflip"] \
        else words["front/up/noflip"]
    assert configuration.on_branch(er50, turned, label)
    assert not configuration.on_branch(er50, turned, other)
    assert not configuration.on_branch(er50, turned, words["back/up/noflip"])


def test_run_exits_2_on_bad_words_and_1_on_a_refused_line(tmp_path, capsys):
    from main import main

    program = tmp_path / "p.weld"

    def run(text):
        program.write_text(text)
        code = main(["run", str(program), "--output", "none"])
        return code, capsys.readouterr().err

    code, err = run(f"movej p={written(TARGET_A)} conf=front/up/sideways\n")
    assert code == 2 and "found conf=front/up/sideways; allowed conf= one of" in err
    assert len(err.strip().splitlines()) == 1
    code, _ = run(f"movej p={written(TARGET_A)} conf=back/down/noflip\n")
    assert code == 1
    code, _ = run(f"movej p={written(TARGET_A)} conf=front/down/noflip\n")
    assert code == 0
