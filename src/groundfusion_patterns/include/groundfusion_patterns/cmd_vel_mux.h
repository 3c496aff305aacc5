// A velocity multiplexer, the logic of yocs_cmd_vel_mux (which Debian 12 does
// not package): several inputs offer velocity commands, each with a priority
// and a timeout; the highest-priority input whose last command is younger
// than its timeout owns the output, and only its commands are forwarded. A
// lower input is ignored while a higher one is active; when the owner times
// out, the output goes to the next active input (at its next command), or to
// none (idle: the node publishes one zero command, see update()).
//
// Unlike yocs, which keeps the output with a lower input until that input
// times out even when a higher one was active before, ownership here is a
// pure function of the inputs' last command times: active(t) is the same
// whichever order the commands came in.
//
// ROS-free, not thread-safe (one thread offers and updates). Units: seconds
// (any monotonic clock; a clock that jumps back makes the inputs offered
// before the jump inactive), m/s, rad/s.
#pragma once

#include <string>
#include <vector>

namespace groundfusion_patterns {

struct CmdVelMuxInput {
  std::string name;        // as published on ~active; not empty, not "idle"
  std::string topic;       // the geometry_msgs/Twist topic (the node's concern)
  double timeout_s = 0.5;  // a command keeps the input active this long, > 0
  int priority = 0;        // higher wins; distinct among the inputs
};

struct CmdVelMuxConfig {
  std::vector<CmdVelMuxInput> inputs;  // at least one
  double check_period_s = 0.02;        // the node's timeout check, > 0

  /// Throws std::invalid_argument naming the input (by its index and name)
  /// and the field: no inputs, an empty or "idle" name or empty topic, a
  /// timeout not > 0 (or not finite), a name, topic or priority used twice.
  void validate() const;
};

/// The name ~active carries when no input owns the output (as yocs).
constexpr const char* kCmdVelMuxIdle = "idle";

class CmdVelMux {
 public:
  /// Validates `config` (std::invalid_argument).
  explicit CmdVelMux(const CmdVelMuxConfig& config);

  /// A command from input `name` at `t_s`: it refreshes the input, and
  /// returns whether it is forwarded now (the input owns the output after
  /// it). A non-finite `v_mps` or `w_radps` is not a command: it refreshes
  /// nothing and is not forwarded. Throws std::invalid_argument for a name
  /// that is not an input's.
  bool offer(const std::string& name, double t_s, double v_mps, double w_radps);

  /// The owner at `t_s`: the highest-priority input whose last command is
  /// younger than its timeout (0 <= t_s - last < timeout_s); "" = idle.
  std::string active(double t_s) const;

  struct Change {
    bool changed = false;    // the owner differs from the one update() last reported
    std::string owner;       // the owner now ("" = idle)
    bool went_idle = false;  // an owner timed out and none is left: publish one zero command
  };
  /// Compares the owner at `t_s` with the last one reported (initially
  /// idle): call it after every offer and on a timer. went_idle is set once
  /// per transition from an owner to idle, so one zero command goes out (the
  /// Kobuki stops by itself anyway when commands stop: kobuki_node's
  /// cmd_vel_timeout, 0.6 s; the zero stops it at once).
  Change update(double t_s);

  const CmdVelMuxConfig& config() const { return config_; }

 private:
  int indexOf(const std::string& name) const;

  CmdVelMuxConfig config_;
  std::vector<double> last_t_s_;  // per input, of its last command
  std::vector<bool> seen_;        // per input, a command was offered
  std::string reported_;          // the owner last reported by update()
};

}  // namespace groundfusion_patterns
