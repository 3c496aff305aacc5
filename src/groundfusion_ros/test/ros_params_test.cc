#include "groundfusion_ros/ros_params.h"
#include "groundfusion_ros/slam_status.h"

#include <gtest/gtest.h>
#include <ros/ros.h>

#include <algorithm>
#include <cstdlib>

namespace groundfusion_ros {
namespace {

// Each test uses its own private namespace on the parameter server.
ros::NodeHandle freshNamespace(const std::string& name) {
  ros::NodeHandle nh("~" + name);
  nh.deleteParam("");
  return nh;
}

TEST(RosParamsTest, ShippedConfigLoadsAndStatesTheDefaults) {
  ros::NodeHandle nh("shipped");
  ASSERT_TRUE(nh.hasParam("map_frame")) << "config/slam.yaml was not loaded by the .test file";
  const SlamNodeConfig c = loadSlamNodeConfig(nh);
  EXPECT_EQ(c.ros.base_frame, "base_footprint");
  // Every key of the file is one the loader knows (no typo silently ignored).
  EXPECT_TRUE(c.unknown.empty()) << "config/slam.yaml has a key the loader ignores: " << c.unknown.front();
  // The file documents the defaults, it does not restate them differently:
  // every value it sets is the one the node has without it.
  const SlamNodeConfig defaults = loadSlamNodeConfig(freshNamespace("shipped_defaults"));
  ASSERT_EQ(c.effective.size(), defaults.effective.size());
  for (size_t i = 0; i < c.effective.size(); ++i) {
    EXPECT_EQ(c.effective[i], defaults.effective[i]) << "config/slam.yaml's " << c.effective[i].first
                                                     << " differs from the default";
  }
  // The fusion weights live in config/fusion.yaml alone: a copy here would
  // override that file (and did).
  for (const char* key : {"fusion_mode", "balance_scale", "fixed_weight", "weight_min", "weight_max"}) {
    EXPECT_FALSE(nh.hasParam(key)) << "config/slam.yaml sets " << key << ", which belongs to config/fusion.yaml";
  }
}

TEST(RosParamsTest, WithoutParametersTheNodeRunsFusionYamlsWeights) {
  // A node started with no parameter file at all.
  const SlamNodeConfig c = loadSlamNodeConfig(freshNamespace("defaults"));
  EXPECT_EQ(c.ros.map_frame, "map");
  std::string fusion_yaml;
  ASSERT_TRUE(ros::NodeHandle("~").getParam("fusion_yaml", fusion_yaml));
  groundfusion::SlamSystemConfig shipped;
  groundfusion::loadFusionConfig(fusion_yaml, &shipped);
  const groundfusion::FusionConfig& f = c.mapper.system.fusion;
  EXPECT_EQ(f.mode, shipped.fusion.mode);
  EXPECT_EQ(f.balance_scale, shipped.fusion.balance_scale);
  EXPECT_EQ(f.fixed_weight, shipped.fusion.fixed_weight);
  EXPECT_EQ(f.weight_min, shipped.fusion.weight_min);
  EXPECT_EQ(f.weight_max, shipped.fusion.weight_max);
  EXPECT_EQ(f.planar_weight, shipped.fusion.planar_weight);
  EXPECT_EQ(f.weak_weight, shipped.fusion.weak_weight);
  EXPECT_EQ(f.interval_power, shipped.fusion.interval_power);
  // The ROS parameters override the file, which overrides the core.
  ros::NodeHandle nh = freshNamespace("override");
  nh.setParam("fusion_config", fusion_yaml);
  nh.setParam("fixed_weight", 0.6);
  const SlamNodeConfig o = loadSlamNodeConfig(nh);
  EXPECT_EQ(o.mapper.system.fusion.fixed_weight, 0.6);
  EXPECT_EQ(o.mapper.system.fusion.weight_min, shipped.fusion.weight_min);
}

TEST(RosParamsTest, MisspeltParametersAreNamed) {
  ros::NodeHandle nh = freshNamespace("misspelt");
  nh.setParam("weight_mni", 0.2);
  nh.setParam("keyframe_distance", 0.5);
  nh.setParam("map_frame", "world");
  const SlamNodeConfig c = loadSlamNodeConfig(nh);
  EXPECT_EQ(c.unknown, (std::vector<std::string>{"keyframe_distance", "weight_mni"}));
  EXPECT_EQ(c.ros.map_frame, "world");
  const auto it = std::find(c.effective.begin(), c.effective.end(),
                            std::pair<std::string, std::string>("map_frame", "world"));
  EXPECT_NE(it, c.effective.end());
}

// ~save_map names a folder inside ~map_dir; a path, '..' or a hidden name is
// refused (a caller on the network may not write elsewhere).
TEST(RosParamsTest, SavesStayInsideTheMapDirectory) {
  SlamRosConfig c;
  c.map_dir = "/data/maps";
  std::string why;
  EXPECT_EQ(saveDirectory(c, "", &why), "/data/maps");
  EXPECT_EQ(saveDirectory(c, "office_2-1.v2", &why), "/data/maps/office_2-1.v2");
  for (const std::string& bad : std::vector<std::string>{"..", "../x", "/tmp/x", "a/b", ".hidden", "a b", "x;y",
                                                          std::string(101, 'x')}) {
    why.clear();
    EXPECT_EQ(saveDirectory(c, bad, &why), "") << bad;
    EXPECT_NE(why.find("refused the name '" + bad + "'"), std::string::npos) << why;
  }
  // The default folder: $ROS_HOME/groundfusion_maps.
  c.map_dir.clear();
  const char* ros_home = std::getenv("ROS_HOME");
  const char* home = std::getenv("HOME");
  const std::string old_ros_home = ros_home ? ros_home : "", old_home = home ? home : "";
  ::setenv("ROS_HOME", "/var/ros", 1);
  EXPECT_EQ(mapDirectory(c), "/var/ros/groundfusion_maps");
  ::unsetenv("ROS_HOME");
  ::setenv("HOME", "/home/robot", 1);
  EXPECT_EQ(mapDirectory(c), "/home/robot/.ros/groundfusion_maps");
  if (ros_home) ::setenv("ROS_HOME", old_ros_home.c_str(), 1);
  ::setenv("HOME", old_home.c_str(), 1);
}

// The per-problem log throttle stays bounded when messages name changing frame
// ids (fault: one entry per frame id, for ever).
TEST(SlamStatusTest, ProblemThrottleIsBounded) {
  ProblemThrottle t;
  size_t logged = 0;
  std::string last;
  for (int i = 0; i < 1000; ++i) {
    std::string frame = "frame_";
    for (int k = i; k > 0; k /= 26) frame += static_cast<char>('a' + k % 26);
    last = "colour " + frame + ": encoding 'mono16' is not supported";
    logged += t.shouldLog(last);
    ASSERT_LE(t.size(), ProblemThrottle::kMaxKinds);
  }
  EXPECT_EQ(logged, 1000u);    // each new kind is logged once
  EXPECT_FALSE(t.shouldLog(last));  // and a recent one is throttled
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
  EXPECT_DOUBLE_EQ(loadSlamNodeConfig(nh).mapper.system.fusion.balance_scale, 2.0);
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
