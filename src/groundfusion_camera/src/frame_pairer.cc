#include "groundfusion_camera/frame_pairer.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace groundfusion_camera {

void FramePairer::pushColour(const cv::Mat& image, ColourFormat format, int64_t device_time_us,
                             double host_time_s) {
  push(Image{image, format, device_time_us, host_time_s, false, 0}, true);
}

void FramePairer::pushDepth(const cv::Mat& image, int64_t device_time_us, double host_time_s, bool has_index,
                            int64_t index) {
  push(Image{image, ColourFormat::kRgb8, device_time_us, host_time_s, has_index, index}, false);
}

void FramePairer::push(Image image, bool is_colour) {
  std::deque<Image>& mine = is_colour ? colours_ : depths_;
  std::deque<Image>& others = is_colour ? depths_ : colours_;
  size_t best = others.size();
  double best_dt = tolerance_us_;
  for (size_t i = 0; i < others.size(); ++i) {
    const double dt = std::abs(static_cast<double>(others[i].device_time_us - image.device_time_us));
    if (dt <= best_dt) {
      best = i;
      best_dt = dt;
    }
  }
  if (best == others.size()) {
    mine.push_back(std::move(image));
    if (mine.size() > kDepth) {
      mine.pop_front();
      ++unmatched_;
    }
    return;
  }
  const Image& partner = others[best];
  const Image& colour = is_colour ? image : partner;
  const Image& depth = is_colour ? partner : image;
  RawFrame f;
  f.colour = colour.mat;
  f.colour_format = colour.format;
  f.colour_device_time_us = colour.device_time_us;
  f.depth = depth.mat;
  f.depth_device_time_us = depth.device_time_us;
  f.has_frame_index = depth.has_index;
  f.frame_index = depth.index;
  f.host_time_s = std::max(colour.host_time_s, depth.host_time_s);
  // What waited longer than the pair will not pair any more.
  const int64_t t = std::min(colour.device_time_us, depth.device_time_us);
  unmatched_ += static_cast<int64_t>(best + mine.size());
  others.erase(others.begin(), others.begin() + best + 1);
  mine.clear();
  while (!others.empty() && others.front().device_time_us < t) {
    others.pop_front();
    ++unmatched_;
  }
  ready_.push_back(std::move(f));
  if (ready_.size() > kDepth) {
    ready_.pop_front();
    ++unmatched_;
  }
}

bool FramePairer::pop(RawFrame* frame) {
  if (ready_.empty()) return false;
  *frame = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

void FramePairer::clear() {
  colours_.clear();
  depths_.clear();
  ready_.clear();
}

}  // namespace groundfusion_camera
