"""The closed-form IK as portable C99, generated from a robot file (``main.py export-c``).

The C is a port of the numba kernels of :mod:`kinematics.analytic` (one C fragment per
Python module, in ``c/``, each function named as its Python original without the leading
underscore), reading the same flat ``geometry`` array (:mod:`kinematics.analytic.layout`)
as constants. :mod:`.prelude` writes what every fragment relies on: the scalar type
(``real``: double or float), its math functions and literals, the layout's indices and the
robot's numbers.
"""
