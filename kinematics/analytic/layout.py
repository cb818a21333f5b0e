"""Where each part of a prepared chain lies in its flat ``geometry`` array.

One float64 array per chain, so that a compiled call unboxes one argument
however the chain is solved (numba unboxes each array argument separately, and
a tuple of a dozen arrays costs more than the arithmetic of a whole solve).
"""

# Scalars
KIND = 0  # KIND_* below
REVERSED = 1  # 1.0: the solver runs on the reversed chain (target inverted, joints reversed)
CASE = 2  # PositionCase of the 3R positioning chain (spherical and 3R kinds)
NJ = 3  # joints: 3 or 6
RANK = 4  # three-parallel: rank of the coupling matrix Q (1 or 2)
QROW = 5  # three-parallel, rank 1: the row of Q that gives theta5
CONST_A = 6  # three-parallel: constants of the two theta1 equations
CONST_B = 7
# MDH solver chain (spherical and 3R kinds), padded to 6 joints
CA = 8
SA = 14
A = 20
D = 26
POINT = 32  # the placed point in frame 3
PRE_INV = 35  # (4, 4) world -> frame 0
POST_INV = 51  # (4, 4) TCP -> frame 6 (or 3)
# POE solver chain (three-parallel kinds): H (6, 3), P (7, 3), TCP rotation at q = 0
SH = 67
SP = 85
SRM = 106
Q = 115  # (2, 2) coupling matrix
QINV = 119  # its inverse (rank 2)
QN = 123  # a left null vector of Q (rank 1)
E = 125  # a unit vector across the parallel axes
SIGN = 128  # (6,) +-1: each axis along or against the parallel direction
# The original chain as POE, in joint values q, for the FK check
CH = 134
CP = 152
CRM = 173
SHIFT = 182  # theta_original[PERM[k]] = theta_solver[k] + SHIFT[k]
PERM = 188
OFFSET = 194  # theta = q + OFFSET (the original chain's offsets)
VERIFY = 200  # 1.0: check each solution's FK (solvers with polynomial roots, see batch)
DIRECT = 201  # 1.0: PERM is the identity and SHIFT zero (the solver's theta are the chain's)
PLAIN = 202  # 1.0: PRE_INV and POST_INV are the identity
SIZE = 203

KIND_POSITION = 0
KIND_SPHERICAL = 1
KIND_PARALLEL = 2
