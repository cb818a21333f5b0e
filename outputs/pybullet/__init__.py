"""The PyBullet transport: the simulation (``sim``) and the checks every output is given.

``bullet`` is the plumbing (silenced native output, errors as OutputError),
``collision`` the trajectory's collision check, ``urdf_source`` the URDF an
output loads and its FK check, ``checks`` those two handed to an output's
base class, ``sim_output`` the simulated robot.
"""
