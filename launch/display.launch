<?xml version="1.0"?>
<!-- The controller's robot in RViz: robot_state_publisher turns the controller's
     /joint_states (python main.py replay ... -output ros) into /tf, RViz draws it.
       roslaunch launch/display.launch robot:=er50          (or robot:=leg)
       roslaunch launch/display.launch robot:=leg rviz:=false  (TF only, no window)
     Paths are relative to this file, so the checkout need not be a ROS package. -->
<launch>
  <arg name="robot" default="er50" doc="er50 or leg: urdf/ROBOT.urdf, config/rviz/ROBOT.rviz"/>
  <arg name="rviz" default="true" doc="start RViz with the saved configuration"/>
  <arg name="joint_states" default="/joint_states" doc="topic the controller publishes on"/>

  <param name="robot_description" textfile="$(dirname)/../urdf/$(arg robot).urdf"/>

  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher">
    <remap from="joint_states" to="$(arg joint_states)"/>
  </node>

  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz"
        args="-d $(dirname)/../config/rviz/$(arg robot).rviz"/>
</launch>
