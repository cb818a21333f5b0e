"""A ``weave`` instruction's arguments (operator units, checked by :mod:`programs.syntax`)
as a :class:`motion.weave.Weave` (SI units, radians).

The old ``dwell=S`` keeps its meaning: at each edge, and for the triangle on the centre
line as well; ``dwell_left= dwell_centre= dwell_right=`` are seconds with ``freq=`` and mm
of seam with ``length=``.
"""

from __future__ import annotations

from motion.weave import Weave
from units import deg_to_rad, mm_to_m


def weave_of(args) -> Weave:
    """The weave of a ``weave`` instruction's ``args`` ({key: programs.syntax.Value})."""
    def value(key, default=0.0) -> float:
        return float(args[key].value) if key in args else default

    by_length = "length" in args
    dwell_scale = 1e-3 if by_length else 1.0  # mm of seam -> m; seconds stay seconds
    left, centre, right = (value(k) * dwell_scale for k in
                           ("dwell_left", "dwell_centre", "dwell_right"))
    if "dwell" in args:  # the old form (by time only)
        left = right = value("dwell")
        centre = left if args["shape"].value == "triangle" else 0.0
    return Weave(args["shape"].value, float(mm_to_m(value("width"))),
                 None if by_length else value("freq"),
                 float(mm_to_m(value("length"))) if by_length else None,
                 left, centre, right, float(deg_to_rad(value("angle"))),
                 float(deg_to_rad(value("tilt"))), float(mm_to_m(value("bias"))))
