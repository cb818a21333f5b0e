"""The ROS 2 transport (rclpy from wheels, in a venv of its own: ``.venv-ros2``).

``output`` is the ``ros2`` output (controller and state modes) in the
controller's process; ``node`` is the rclpy node it starts as a child process
of the ROS 2 venv's Python; ``protocol`` is their pipe; ``environment`` finds
that Python and sets the domain and localhost-only discovery; ``ik_server``
and ``ik_node`` put the robot's IK on the ROS 2 graph. The controller's
process never imports rclpy (its wheels' start-up hook re-executes every
Python process of the venv they are installed in).
"""
