// Rebuilds the navigation maps (voxels, 2D grid, optionally the OctoMap for a
// display) of a running map on a thread of its own, so that the heavy build
// (seconds of CPU on a large map) never stalls tracking.
//
// Each request() takes a snapshot (through `snapshot`, on this thread at
// normal priority: it may take the driver's lock), builds the maps in a
// short-lived worker at idle CPU priority (SCHED_IDLE, else nice 19: only on
// CPU time tracking leaves), and hands them to `deliver` at normal priority
// again (a driver publishes there). The priorities matter: an idle-priority
// thread holding the tracking thread's lock would stall it, and an
// unprivileged thread cannot raise its priority again. Requests that come
// while a build runs are merged into one. Thread-safe: request() from any thread.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "groundfusion_core/mapper/map_export.h"

namespace groundfusion {

class BackgroundExporter {
 public:
  struct Callbacks {
    std::function<MapSnapshot()> snapshot;              // the map to export (with surfels)
    std::function<bool()> want_tree;                    // also build the OctoMap (e.g. a display subscribes)
    std::function<void(NavigationMaps&&)> deliver;      // the result
    std::function<void(const std::string&)> failed;     // what went wrong in a build
  };

  BackgroundExporter(const MapExportConfig& config, Callbacks callbacks);
  ~BackgroundExporter();  // stops the thread (a running build finishes first)
  BackgroundExporter(const BackgroundExporter&) = delete;
  BackgroundExporter& operator=(const BackgroundExporter&) = delete;

  /// Asks for an export (returns at once).
  void request();

 private:
  void loop();
  void exportOnce();

  const MapExportConfig config_;
  const Callbacks callbacks_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool requested_ = false, stop_ = false;
  std::thread thread_;
};

}  // namespace groundfusion
