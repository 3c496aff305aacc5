#include "groundfusion_ros/ros_params.h"

#include <gtest/gtest.h>
#include <ros/ros.h>

namespace groundfusion_ros {
namespace {

// Each test uses its own private namespace on the parameter server.
ros::NodeHandle freshNamespace(const std::string& name) {
  ros::NodeHandle nh("~" + name);
  nh.deleteParam("");
  return nh;
}

TEST(RosParamsTest, ShippedConfigLoads) {
  ros::NodeHandle nh("shipped");
  ASSERT_TRUE(nh.hasParam("fusion_mode")) << "config/slam.yaml was not loaded by the .test file";
  const SlamNodeConfig c = loadSlamNodeConfig(nh);
  std::string mode;
  nh.getParam("fusion_mode", mode);
  EXPECT_EQ(c.fusion_mode, mode);
  EXPECT_EQ(c.base_frame, "base_footprint");
  // Every key of the file is one the loader knows (no typo silently ignored).
  XmlRpc::XmlRpcValue all;
  ASSERT_TRUE(nh.getParam("", all));
  const auto known = c.toKeyValues();
  for (auto it = all.begin(); it != all.end(); ++it) {
    bool found = false;
    for (const auto& kv : known) found |= kv.first == it->first;
    EXPECT_TRUE(found) << "config/slam.yaml has a key the loader ignores: " << it->first;
  }
}

TEST(RosParamsTest, DefaultsWhenUnset) {
  const SlamNodeConfig c = loadSlamNodeConfig(freshNamespace("defaults"));
  EXPECT_EQ(c.map_frame, "map");
  EXPECT_EQ(c.fusion_mode, "adaptive");
}

TEST(RosParamsTest, WrongTypeNamesParameter) {
  ros::NodeHandle nh = freshNamespace("wrong_type");
  nh.setParam("sync_queue_size", "ten");
  try {
    loadSlamNodeConfig(nh);
    FAIL() << "expected ParameterError";
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find("sync_queue_size"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("int"), std::string::npos) << e.what();
  }
}

TEST(RosParamsTest, IntAcceptedForDouble) {
  ros::NodeHandle nh = freshNamespace("int_double");
  nh.setParam("balance_scale", 2);
  EXPECT_DOUBLE_EQ(loadSlamNodeConfig(nh).balance_scale, 2.0);
}

TEST(RosParamsTest, ContradictoryWeightsRefused) {
  ros::NodeHandle nh = freshNamespace("contradictory");
  nh.setParam("weight_min", 0.8);
  nh.setParam("weight_max", 0.2);
  try {
    loadSlamNodeConfig(nh);
    FAIL() << "expected ParameterError";
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find("weight_min"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("weight_max"), std::string::npos) << e.what();
  }
}

TEST(RosParamsTest, InvalidValuesRefused) {
  {
    ros::NodeHandle nh = freshNamespace("bad_mode");
    nh.setParam("fusion_mode", "magic");
    EXPECT_THROW(loadSlamNodeConfig(nh), ParameterError);
  }
  {
    ros::NodeHandle nh = freshNamespace("same_frames");
    nh.setParam("odom_frame", "map");
    EXPECT_THROW(loadSlamNodeConfig(nh), ParameterError);
  }
  {
    ros::NodeHandle nh = freshNamespace("slash_frame");
    nh.setParam("base_frame", "/base_footprint");
    EXPECT_THROW(loadSlamNodeConfig(nh), ParameterError);
  }
  {
    ros::NodeHandle nh = freshNamespace("queue");
    nh.setParam("sync_queue_size", 0);
    EXPECT_THROW(loadSlamNodeConfig(nh), ParameterError);
  }
  {
    ros::NodeHandle nh = freshNamespace("octomap_range");
    nh.setParam("octomap_resolution_m", 0.01);
    nh.setParam("octomap_max_range_m", 4.0);  // 400 voxels
    try {
      loadSlamNodeConfig(nh);
      ADD_FAILURE() << "a 400-voxel OctoMap ray accepted";
    } catch (const ParameterError& e) {
      EXPECT_NE(std::string(e.what()).find("octomap_max_range_m"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("octomap_resolution_m"), std::string::npos) << e.what();
    }
  }
  {
    ros::NodeHandle nh = freshNamespace("cloud_voxel");
    nh.setParam("map_cloud_voxel_m", -0.01);
    try {
      loadSlamNodeConfig(nh);
      ADD_FAILURE() << "a negative map_cloud_voxel_m accepted";
    } catch (const ParameterError& e) {
      EXPECT_NE(std::string(e.what()).find("map_cloud_voxel_m"), std::string::npos) << e.what();
    }
  }
  {
    ros::NodeHandle nh = freshNamespace("track_only_run");
    nh.setParam("max_track_only_frames", 0);
    try {
      loadSlamNodeConfig(nh);
      ADD_FAILURE() << "max_track_only_frames = 0 accepted";
    } catch (const ParameterError& e) {
      EXPECT_NE(std::string(e.what()).find("max_track_only_frames"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace groundfusion_ros

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "ros_params_test");
  ros::NodeHandle nh;  // starts the node so the parameter server is reachable
  return RUN_ALL_TESTS();
}
