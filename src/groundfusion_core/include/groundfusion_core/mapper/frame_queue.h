// The queue between a driver's input (the camera callback) and the thread
// that processes frames: bounded, and when it is full the oldest waiting
// frame is dropped (and counted by the caller), so that the processing never
// falls further behind the camera than the queue. Thread-safe: any number of
// producers, one or more consumers.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <utility>

namespace groundfusion {

template <typename T>
class FrameQueue {
 public:
  /// capacity >= 1, else std::invalid_argument.
  explicit FrameQueue(int capacity) : capacity_(static_cast<size_t>(capacity)) {
    if (capacity < 1) throw std::invalid_argument("FrameQueue: capacity must be >= 1");
  }

  /// Appends `item`, first dropping the oldest entries of a full queue.
  /// Returns how many were dropped. After stop(), nothing is queued (returns 0).
  size_t push(T item) {
    size_t dropped = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopped_) return 0;
      while (queue_.size() >= capacity_) {
        queue_.pop_front();
        ++dropped;
      }
      queue_.push_back(std::move(item));
    }
    cv_.notify_one();
    return dropped;
  }

  /// Waits for the oldest entry and moves it to *out; false once stop() was called.
  bool pop(T* out) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return !queue_.empty() || stopped_; });
    if (stopped_) return false;
    *out = std::move(queue_.front());
    queue_.pop_front();
    return true;
  }

  /// Wakes every waiting pop() (they return false) and refuses new entries.
  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopped_ = true;
      queue_.clear();
    }
    cv_.notify_all();
  }

  size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return queue_.size();
  }

 private:
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<T> queue_;
  bool stopped_ = false;
};

}  // namespace groundfusion
