// Standalone SLAM node: loads the same nodelet class (groundfusion_ros/SlamNodelet)
// in-process with nodelet::Loader, for users who do not run a nodelet manager.
//   rosrun groundfusion_ros slam_node __name:=slam _fusion_mode:=adaptive ...
// Parameters, topics and services are those of the nodelet, in this node's
// private namespace. Threads: the loader's worker threads run the callbacks.
#include <nodelet/loader.h>
#include <ros/ros.h>

#include <string>
#include <vector>

int main(int argc, char** argv) {
  ros::init(argc, argv, "slam");
  nodelet::Loader loader(false);  // no load/unload services: just this nodelet
  const nodelet::M_string remappings(ros::names::getRemappings());
  const nodelet::V_string nodelet_argv;
  if (!loader.load(ros::this_node::getName(), "groundfusion_ros/SlamNodelet", remappings, nodelet_argv)) {
    ROS_FATAL("cannot load the nodelet groundfusion_ros/SlamNodelet (is the package built and sourced?)");
    return 1;
  }
  ros::spin();
  return 0;
}
