# The velocity multiplexer (groundfusion_patterns/cmd_vel_mux, the yocs_cmd_vel_mux
# format) in the Kobuki arrangement, highest priority first. The owner of the
# output is the highest-priority input that sent a command within its timeout;
# its commands go to the base (launch/base_mux.launch remaps ~output to
# /mobile_base/commands/velocity). docs/nodes/cmd_vel_mux.md has the details.
#   name: shown on /cmd_vel_mux/active; topic: geometry_msgs/Twist in;
#   timeout: s, an input is active this long after its last command;
#   priority: int, higher wins, distinct.
subscribers:
  # A safety controller (e.g. kobuki_safety_controller built from source): backs
  # off on bumper / cliff / wheel-drop events, above everything else.
  - name: safety_controller
    topic: /cmd_vel_mux/input/safety_controller
    timeout: 0.2
    priority: 10
  # A joystick or keyboard teleop.
  - name: teleop
    topic: /cmd_vel_mux/input/teleop
    timeout: 0.5
    priority: 7
  # A navigation stack (move_base's cmd_vel remapped here).
  - name: navigation
    topic: /cmd_vel_mux/input/navi
    timeout: 0.5
    priority: 5
  # The movement-pattern executor (launch/patterns.launch with mux:=true).
  - name: patterns
    topic: /cmd_vel_mux/input/patterns
    timeout: 0.5
    priority: 3
