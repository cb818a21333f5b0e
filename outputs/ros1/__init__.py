"""The ROS 1 transport: ``output`` (the ``ros`` output, in the controller's process),
``node`` (the rospy node it starts as a child process), ``protocol`` (their pipe)."""
