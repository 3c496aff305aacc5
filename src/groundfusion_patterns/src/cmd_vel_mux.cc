#include "groundfusion_patterns/cmd_vel_mux.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace groundfusion_patterns {

namespace {

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string label(size_t i, const CmdVelMuxInput& in) {
  return "input " + std::to_string(i) + (in.name.empty() ? std::string(" (unnamed)") : " '" + in.name + "'");
}

}  // namespace

void CmdVelMuxConfig::validate() const {
  if (inputs.empty()) throw std::invalid_argument("at least one input is needed, got none");
  if (!(check_period_s > 0.0) || !std::isfinite(check_period_s))
    throw std::invalid_argument("check_period_s must be > 0, got " + num(check_period_s));
  for (size_t i = 0; i < inputs.size(); ++i) {
    const CmdVelMuxInput& in = inputs[i];
    const std::string who = label(i, in);
    if (in.name.empty()) throw std::invalid_argument(who + ": name must not be empty");
    if (in.name == kCmdVelMuxIdle)
      throw std::invalid_argument(who + ": name '" + kCmdVelMuxIdle +
                                  "' is reserved (~active says it when no input is active)");
    if (in.topic.empty()) throw std::invalid_argument(who + ": topic must not be empty");
    if (!(in.timeout_s > 0.0) || !std::isfinite(in.timeout_s))
      throw std::invalid_argument(who + ": timeout must be > 0 s, got " +
                                  num(in.timeout_s));
    for (size_t j = 0; j < i; ++j) {
      const CmdVelMuxInput& other = inputs[j];
      const std::string both = who + " and " + label(j, other);
      if (in.name == other.name) throw std::invalid_argument(both + ": the same name");
      if (in.topic == other.topic)
        throw std::invalid_argument(both + ": the same topic '" + in.topic + "'");
      if (in.priority == other.priority)
        throw std::invalid_argument(both + ": the same priority " +
                                    std::to_string(in.priority) + " (priorities must be distinct)");
    }
  }
}

CmdVelMux::CmdVelMux(const CmdVelMuxConfig& config) : config_(config) {
  config_.validate();
  last_t_s_.assign(config_.inputs.size(), 0.0);
  seen_.assign(config_.inputs.size(), false);
}

int CmdVelMux::indexOf(const std::string& name) const {
  for (size_t i = 0; i < config_.inputs.size(); ++i)
    if (config_.inputs[i].name == name) return static_cast<int>(i);
  return -1;
}

bool CmdVelMux::offer(const std::string& name, double t_s, double v_mps, double w_radps) {
  const int i = indexOf(name);
  if (i < 0) throw std::invalid_argument("no input named '" + name + "'");
  if (!std::isfinite(v_mps) || !std::isfinite(w_radps) || !std::isfinite(t_s)) return false;
  last_t_s_[i] = t_s;
  seen_[i] = true;
  return active(t_s) == name;
}

std::string CmdVelMux::active(double t_s) const {
  int best = -1;
  for (size_t i = 0; i < config_.inputs.size(); ++i) {
    if (!seen_[i]) continue;
    const double age_s = t_s - last_t_s_[i];
    if (!(age_s >= 0.0 && age_s < config_.inputs[i].timeout_s)) continue;
    if (best < 0 || config_.inputs[i].priority > config_.inputs[best].priority) best = static_cast<int>(i);
  }
  return best < 0 ? std::string() : config_.inputs[best].name;
}

CmdVelMux::Change CmdVelMux::update(double t_s) {
  Change c;
  c.owner = active(t_s);
  c.changed = c.owner != reported_;
  c.went_idle = c.changed && c.owner.empty();
  reported_ = c.owner;
  return c;
}

}  // namespace groundfusion_patterns
