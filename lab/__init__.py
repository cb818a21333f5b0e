"""The kinematics lab: symbolic FK and Jacobians from a robot file, checked against the model.

``derive(model)`` runs SymPy once per robot file (cached on disk, see
:mod:`lab.cache`) and returns the symbolic FK, the geometric Jacobian, the
factored singular determinant with each factor solved and explained
(:mod:`lab.singularities`), and generated code (:mod:`lab.codegen`).
For a display: :func:`summary` (strings) and :func:`manipulability_slice`
(a grid to plot). :func:`fast_jacobian` is the generated Jacobian, faster
than the toolbox's ``jacob0`` (see ``bench/lab_bench.py``); it is opt-in.
"""

from __future__ import annotations

from lab.cache import DerivationCache
from lab.derivation import Derivation, LabSummary, derive, summary
from lab.singularities import FactorRole, SingularCondition
from lab.workspace import ManipulabilitySlice, manipulability_slice


def fast_jacobian(model, cache: DerivationCache | None = None):
    """Generated ``jacobian(q)``: q (n,) [rad] -> (6, n), same rows as ``model.jacobian``.

    Derives on first use for a robot file (seconds), then loads from the cache.
    """
    return derive(model, cache).jacobian_function


def batch_jacobian(model, cache: DerivationCache | None = None):
    """Generated ``jacobian(q)`` for many configurations: q (..., n) [rad] -> (..., 6, n)."""
    return derive(model, cache).batch_jacobian_function


__all__ = [
    "DerivationCache", "Derivation", "FactorRole", "LabSummary", "ManipulabilitySlice",
    "SingularCondition", "batch_jacobian", "derive", "fast_jacobian", "manipulability_slice",
    "summary",
]
