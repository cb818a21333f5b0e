"""The command line, one module per command group.

Each module defines ``register(subparsers)``, which adds its commands and sets
``handler`` on each; :mod:`main` lists the modules. Handlers take the parsed
arguments, print their result and return the exit code: 0 done, 1 the robot
cannot do it (unreachable, infeasible), 2 bad input.
"""
