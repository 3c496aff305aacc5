cmake_minimum_required(VERSION 3.10)
project(groundfusion_msgs)

find_package(catkin REQUIRED COMPONENTS message_generation std_msgs actionlib_msgs)

add_message_files(FILES
  BumperEvent.msg
  CliffEvent.msg
  Octomap.msg
  TrackingHealth.msg
)
add_service_files(FILES
  SaveMap.srv
  SetFusionMode.srv
)
add_action_files(FILES
  ExecutePattern.action
)
generate_messages(DEPENDENCIES std_msgs actionlib_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs actionlib_msgs)
