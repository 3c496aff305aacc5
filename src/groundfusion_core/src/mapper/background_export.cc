#include "groundfusion_core/mapper/background_export.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <exception>

namespace groundfusion {

BackgroundExporter::BackgroundExporter(const MapExportConfig& config, Callbacks callbacks)
    : config_(config), callbacks_(std::move(callbacks)) {
  config_.validate();
  thread_ = std::thread(&BackgroundExporter::loop, this);
}

BackgroundExporter::~BackgroundExporter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void BackgroundExporter::request() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    requested_ = true;
  }
  cv_.notify_one();
}

void BackgroundExporter::loop() {
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return requested_ || stop_; });
      if (stop_) return;
      requested_ = false;
    }
    try {
      exportOnce();
    } catch (const std::exception& e) {
      if (callbacks_.failed) callbacks_.failed(e.what());
    }
  }
}

void BackgroundExporter::exportOnce() {
  const MapSnapshot s = callbacks_.snapshot();
  if (s.surfels.size() == 0) return;
  const bool with_tree = callbacks_.want_tree && callbacks_.want_tree();
  NavigationMaps maps;
  std::exception_ptr failure;
  std::thread worker([&] {
    sched_param idle{};
    if (pthread_setschedparam(pthread_self(), SCHED_IDLE, &idle) != 0) {
      setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
    }
    try {
      maps = buildNavigationMaps(s, config_, with_tree);
    } catch (...) {
      failure = std::current_exception();
    }
  });
  worker.join();
  if (failure) std::rethrow_exception(failure);
  callbacks_.deliver(std::move(maps));
}

}  // namespace groundfusion
