// Pairs colour and depth images that arrive separately (libfreenect's two
// callbacks, OpenNI2's two streams) by their device capture times.
//
// The last few images of each kind wait (kDepth of them); a new image pairs
// with the waiting image of the other kind captured nearest to it, if within
// the tolerance. The pair is ready for pop(); the images older than the pair's
// are discarded (counted in unmatched()), as are images pushed out of a full
// queue. The two streams may run a frame apart (one sensor's thread a period
// behind the other's) without losing pairs. Ready pairs come out oldest first;
// at most kDepth wait (a slow consumer loses the oldest). Not thread-safe: the
// sources call it under their own lock.
#pragma once

#include <cstdint>
#include <deque>

#include "groundfusion_camera/raw_frame.h"

namespace groundfusion_camera {

class FramePairer {
 public:
  static constexpr size_t kDepth = 3;

  explicit FramePairer(double tolerance_s = 1.0 / 60.0) : tolerance_us_(tolerance_s * 1e6) {}

  void pushColour(const cv::Mat& image, ColourFormat format, int64_t device_time_us, double host_time_s);
  void pushDepth(const cv::Mat& image, int64_t device_time_us, double host_time_s, bool has_index = false,
                 int64_t index = 0);
  /// The oldest ready pair (the `registered` flag is the caller's to set).
  bool pop(RawFrame* frame);
  void clear();
  /// Images discarded without a partner (and ready pairs never taken) since construction.
  int64_t unmatched() const { return unmatched_; }

 private:
  struct Image {
    cv::Mat mat;
    ColourFormat format = ColourFormat::kRgb8;
    int64_t device_time_us = 0;
    double host_time_s = 0.0;
    bool has_index = false;
    int64_t index = 0;
  };
  // Pairs `image` (of one kind) with the nearest in `others`, else queues it in `mine`.
  void push(Image image, bool is_colour);

  double tolerance_us_;
  std::deque<Image> colours_, depths_;
  std::deque<RawFrame> ready_;
  int64_t unmatched_ = 0;
};

}  // namespace groundfusion_camera
