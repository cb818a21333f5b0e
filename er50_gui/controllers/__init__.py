"""The window's logic, without the window: no module here imports tkinter.

:class:`~er50_gui.controllers.operator_state.OperatorState` is the one state
model the window draws; it owns a controller per concept (the log, the
settings, the motion runner, the target, jogging, paths, named poses, the
Kinematics tab), each of which depends only on the ones below it::

    operator_state -> target, jog, path, poses, program, kinematics
                   -> motion_runner, settings -> operator_log
"""
