// cmd_vel_mux: a velocity multiplexer in the yocs_cmd_vel_mux format (which
// Debian 12 does not package), thin over groundfusion_patterns/cmd_vel_mux.h.
//
// ~subscribers, a list of {name, topic, timeout, priority[, short_desc]}:
// one geometry_msgs/Twist subscription per input (a relative topic resolves
// in the node's private namespace, as yocs'). The commands of the owner (the
// highest-priority input active within its timeout) go out on ~output; the
// owner's name, or "idle", on ~active (std_msgs/String, latched, on change).
// A timer every ~check_period_s seconds notices timeouts; when the last
// owner times out one zero command goes out. A bad configuration is a fatal
// error naming the entry and the field, and the node exits non-zero: a
// safety component must not run half-configured. Non-finite commands are
// dropped (throttled error) and do not keep their input active.
//
// Threading: single-threaded (ros::spin runs the callbacks and the timer);
// time is ros::Time::now() (sim time with /use_sim_time).
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <std_msgs/String.h>

#include <cmath>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "groundfusion_patterns/cmd_vel_mux.h"
#include "groundfusion_ros_common/param_reader.h"

namespace gp = groundfusion_patterns;

namespace {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

double number(XmlRpc::XmlRpcValue& v, const std::string& where) {
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(v);
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return static_cast<int>(v);
  throw ConfigError(where + " must be a number");
}

/// ~subscribers (yocs format) onto the config; topics resolved with `pnh`.
gp::CmdVelMuxConfig readConfig(const ros::NodeHandle& pnh) {
  const std::string param = pnh.resolveName("subscribers");
  gp::CmdVelMuxConfig config;
  config.check_period_s = groundfusion_ros::param(pnh, "check_period_s", config.check_period_s);
  XmlRpc::XmlRpcValue list;
  if (!pnh.getParam("subscribers", list))
    throw ConfigError("parameter " + param + " is not set (a list of {name, topic, timeout, priority})");
  if (list.getType() != XmlRpc::XmlRpcValue::TypeArray)
    throw ConfigError("parameter " + param + " must be a list of {name, topic, timeout, priority}");
  for (int i = 0; i < list.size(); ++i) {
    XmlRpc::XmlRpcValue& e = list[i];
    const std::string where = "parameter " + param + "[" + std::to_string(i) + "]";
    if (e.getType() != XmlRpc::XmlRpcValue::TypeStruct)
      throw ConfigError(where + " must be a map {name, topic, timeout, priority}");
    static const std::set<std::string> kKnown = {"name", "topic", "timeout", "priority", "short_desc"};
    for (auto it = e.begin(); it != e.end(); ++it)
      if (!kKnown.count(it->first))
        throw ConfigError(where + ": unknown key '" + it->first + "' (known: name, topic, timeout, priority, short_desc)");
    for (const char* key : {"name", "topic", "timeout", "priority"})
      if (!e.hasMember(key)) throw ConfigError(where + ": '" + key + "' is missing");
    gp::CmdVelMuxInput in;
    if (e["name"].getType() != XmlRpc::XmlRpcValue::TypeString) throw ConfigError(where + ".name must be a string");
    in.name = static_cast<std::string>(e["name"]);
    if (e["topic"].getType() != XmlRpc::XmlRpcValue::TypeString)
      throw ConfigError(where + ".topic must be a string");
    const std::string topic = static_cast<std::string>(e["topic"]);
    try {
      in.topic = topic.empty() ? topic : pnh.resolveName(topic);
    } catch (const ros::Exception& ex) {
      throw ConfigError(where + ".topic '" + topic + "' is not a valid name: " + ex.what());
    }
    in.timeout_s = number(e["timeout"], where + ".timeout");
    if (e["priority"].getType() != XmlRpc::XmlRpcValue::TypeInt)
      throw ConfigError(where + ".priority must be an integer");
    in.priority = static_cast<int>(e["priority"]);
    config.inputs.push_back(in);
  }
  try {
    config.validate();
  } catch (const std::invalid_argument& ex) {
    throw ConfigError("parameter " + param + ": " + ex.what());
  }
  return config;
}

class CmdVelMuxNode {
 public:
  explicit CmdVelMuxNode(ros::NodeHandle pnh) : pnh_(pnh), mux_(readConfig(pnh)) {
    const std::string output = pnh_.resolveName("output");
    for (const gp::CmdVelMuxInput& in : mux_.config().inputs)
      if (in.topic == output) throw ConfigError("input '" + in.name + "' subscribes to the output " + output);
    output_pub_ = pnh_.advertise<geometry_msgs::Twist>("output", 10);
    active_pub_ = pnh_.advertise<std_msgs::String>("active", 1, true);
    publishActive("");
    for (const gp::CmdVelMuxInput& in : mux_.config().inputs) {
      const std::string name = in.name;
      subs_.push_back(pnh_.subscribe<geometry_msgs::Twist>(
          in.topic, 10, [this, name](const geometry_msgs::Twist::ConstPtr& m) { onCommand(name, *m); }));
      ROS_INFO("cmd_vel_mux: input '%s' on %s, priority %d, timeout %.3f s", in.name.c_str(), in.topic.c_str(),
               in.priority, in.timeout_s);
    }
    ROS_INFO("cmd_vel_mux: output on %s, checked every %.3f s", output.c_str(), mux_.config().check_period_s);
    timer_ = pnh_.createTimer(ros::Duration(mux_.config().check_period_s), [this](const ros::TimerEvent&) {
      react(mux_.update(ros::Time::now().toSec()));
    });
  }

 private:
  void onCommand(const std::string& name, const geometry_msgs::Twist& m) {
    const double t_s = ros::Time::now().toSec();
    if (!std::isfinite(m.linear.x) || !std::isfinite(m.linear.y) || !std::isfinite(m.linear.z) ||
        !std::isfinite(m.angular.x) || !std::isfinite(m.angular.y) || !std::isfinite(m.angular.z)) {
      ROS_ERROR_THROTTLE(1.0, "cmd_vel_mux: input '%s': a command with non-finite values dropped", name.c_str());
      return;
    }
    const bool forward = mux_.offer(name, t_s, m.linear.x, m.angular.z);
    react(mux_.update(t_s));
    if (forward) output_pub_.publish(m);
  }

  void react(const gp::CmdVelMux::Change& c) {
    if (c.went_idle) output_pub_.publish(geometry_msgs::Twist());
    if (c.changed) publishActive(c.owner);
  }

  void publishActive(const std::string& owner) {
    std_msgs::String s;
    s.data = owner.empty() ? gp::kCmdVelMuxIdle : owner;
    active_pub_.publish(s);
    ROS_INFO("cmd_vel_mux: active: %s", s.data.c_str());
  }

  ros::NodeHandle pnh_;
  gp::CmdVelMux mux_;
  ros::Publisher output_pub_, active_pub_;
  std::vector<ros::Subscriber> subs_;
  ros::Timer timer_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "cmd_vel_mux");
  ros::NodeHandle pnh("~");
  std::unique_ptr<CmdVelMuxNode> node;
  try {
    node = std::make_unique<CmdVelMuxNode>(pnh);
  } catch (const std::exception& e) {
    ROS_FATAL("cmd_vel_mux: %s; not started", e.what());
    return 1;
  }
  ros::spin();
  return 0;
}
