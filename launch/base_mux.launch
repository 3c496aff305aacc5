<launch>
  <!-- The velocity multiplexer in front of the real Kobuki base (docs/nodes/cmd_vel_mux.md):
       groundfusion_patterns/cmd_vel_mux with config/cmd_vel_mux.yaml, its output on the
       base's velocity topic. Highest priority first:
         /cmd_vel_mux/input/safety_controller  safety_controller  10   0.2 s
         /cmd_vel_mux/input/teleop             teleop              7   0.5 s
         /cmd_vel_mux/input/navi               navigation          5   0.5 s
         /cmd_vel_mux/input/patterns           patterns            3   0.5 s
       The input that sent a command within its timeout and has the highest priority
       drives the base; /cmd_vel_mux/active (latched) names it, or "idle".
       The safety controller is the user's (Debian 12 packages none): e.g.
       kobuki_safety_controller built from source, its ~cmd_vel remapped to
       /cmd_vel_mux/input/safety_controller, so that it backs the base off a bumper
       press, a cliff or a wheel drop over everything else. Pass its launch file as
       safety_launch:=/path/safety_controller.launch to have it started here.
       Nothing else may publish on base_cmd_topic while the mux runs.
         roslaunch launch/base_mux.launch [base_cmd_topic:=/mobile_base/commands/velocity] -->
  <arg name="base_cmd_topic" default="/mobile_base/commands/velocity"/>
  <arg name="config" default="$(dirname)/../config/cmd_vel_mux.yaml"/>
  <arg name="safety_launch" default=""/>

  <node pkg="groundfusion_patterns" type="cmd_vel_mux" name="cmd_vel_mux" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <remap from="~output" to="$(arg base_cmd_topic)"/>
  </node>
  <include if="$(eval safety_launch != '')" file="$(arg safety_launch)"/>
</launch>
