"""A weld program's ``conf=``: one closed-form IK branch, in the project's own words.

The words are :func:`kinematics.explain.branch_words`' ("front / up / noflip", a leg's
"hip normal / knee forward"), written as one token without spaces: each part's last word,
joined by "/" ("front/up/noflip", "normal/forward"), case-insensitive. The last words of
a part's two choices differ (front/back, up/down, noflip/flip; normal/flipped,
forward/back), so a token names one branch and a branch one token.

Only a closed form has branches that mean the same for every target (its labels are the
bits of :mod:`kinematics.analytic`); a numeric or redundant robot's labels do not, and
``conf=`` is refused there.
"""

from __future__ import annotations

import numpy as np

from kinematics import analytic
from kinematics.explain import branch_words


def token(words: str) -> str:
    """ "front / up / noflip" -> "front/up/noflip"; "hip normal / knee forward" ->
    "normal/forward"."""
    return "/".join(part.split()[-1] for part in words.split(" / "))


def branches(model) -> dict[str, int]:
    """token -> branch label of every branch of the model's closed form ({} without one),
    in label order (a 3R chain has 4 branches: its labels' wrist bit means nothing)."""
    if not model.ik_method.closed_form:
        return {}
    found: dict[str, int] = {}
    for label in range(analytic.MAX_ARM_SOLUTIONS):
        found.setdefault(token(branch_words(model, label)), label)
    return found


def name(model, label: int) -> str:
    """A branch label as conf= writes it."""
    return token(branch_words(model, label))


def label(model, text: str) -> int | None:
    """The branch ``text`` names on this robot (None: not one of its tokens)."""
    return branches(model).get(text.lower())


def allowed(model) -> str:
    """What conf= may be on this robot, for an error's 'allowed'."""
    known = branches(model)
    if not known:
        return (f"no conf= on {model.name}: its {model.ik_method.title} has no branches "
                "that mean the same for every target (a target without conf= takes the "
                "solution nearest the current joints)")
    return f"conf= one of {', '.join(known)} for {model.name}"


def on_branch(model, q, label: int, tolerance_rad: float = 1e-6) -> bool:
    """Whether joints q [rad] are a solution of their own FK on branch ``label``: at a
    singularity two branches meet (the wrist's flip and noflip at J5 = 0), and q is on
    both."""
    found = model.ik_all_detailed(model.fk(q), respect_limits=False, q_ref=q, branch=label)
    return bool(found.count) and bool(
        np.min(np.max(np.abs(found.q - np.asarray(q, float)), axis=1)) < tolerance_rad)


def label_at(model, q) -> int:
    """The branch of joints q [rad], from the IK of their own FK (-1: none)."""
    from motion.branch_tracking import label_of

    return label_of(model, q, model.fk(q))
