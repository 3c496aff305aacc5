#include "groundfusion_core/prediction/model_prediction.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace groundfusion {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

void require(const cv::Mat& m, int type, const cv::Size& size, const char* what,
             const char* function = "buildPredictionPyramid") {
  if (m.empty() || m.type() != type || m.size() != size) {
    throw std::invalid_argument(std::string(function) + ": " + what +
                                " must be a non-empty image of type " + std::to_string(type) +
                                " and size " + std::to_string(size.width) + "x" +
                                std::to_string(size.height));
  }
}

// Central-difference gradients where both neighbours carry a surface, and
// the packed photometric records (intensity, gx, gy, 2x2 footprint valid).
// 1 where row `y`'s vertex carries a surface (its z is not NaN), else 0.
inline void validRow(const cv::Mat& vertices, int y, float* out) {
  const float* v = vertices.ptr<float>(y);
  const int w = vertices.cols;
#pragma omp simd
  for (int x = 0; x < w; ++x) out[x] = v[3 * x + 2] == v[3 * x + 2] ? 1.0f : 0.0f;
}

void computeGradients(const cv::Mat& intensity, const cv::Mat& vertices, cv::Mat* gx,
                      cv::Mat* gy, cv::Mat* photometric) {
  const int w = intensity.cols, h = intensity.rows;
  gx->create(h, w, CV_32FC1);
  gy->create(h, w, CV_32FC1);
  photometric->create(h, w, CV_32FC4);
#pragma omp parallel
  {
    // Validity of this row, the row above and the row below (branch-free
    // selects below, so that the loop over a row is vectorised).
    std::vector<float> valid_c(w), valid_u(w), valid_d(w);
#pragma omp for schedule(static)
    for (int y = 0; y < h; ++y) {
      const float* I = intensity.ptr<float>(y);
      float* ox = gx->ptr<float>(y);
      float* oy = gy->ptr<float>(y);
      float* op = photometric->ptr<float>(y);
      const bool inner_row = y >= 1 && y < h - 1;
      const bool has_below = y + 1 < h;
      const float* Iu = intensity.ptr<float>(inner_row ? y - 1 : y);
      const float* Id = intensity.ptr<float>(inner_row ? y + 1 : y);
      float* vc = valid_c.data();
      float* vu = valid_u.data();
      float* vd = valid_d.data();
      validRow(vertices, y, vc);
      validRow(vertices, inner_row ? y - 1 : y, vu);
      validRow(vertices, has_below ? y + 1 : y, vd);
      if (w == 1) {  // no neighbours: no gradient, no 2x2 footprint
        ox[0] = oy[0] = 0.0f;
        op[0] = I[0];
        op[1] = op[2] = op[3] = 0.0f;
        continue;
      }
      // gx where this pixel and both horizontal neighbours have a surface,
      // gy likewise vertically (inner rows and columns only); q where the
      // 2x2 footprint to the lower right has a surface. The first and last
      // columns (no left or right neighbour) apart.
      {
        const bool c = vc[0] != 0.0f;
        const bool q = c && has_below && vc[1] != 0.0f && vd[0] != 0.0f && vd[1] != 0.0f;
        ox[0] = oy[0] = 0.0f;
        op[0] = I[0];
        op[1] = op[2] = 0.0f;
        op[3] = q ? 1.0f : 0.0f;
      }
#pragma omp simd
      for (int x = 1; x < w - 1; ++x) {
        const bool c = vc[x] != 0.0f;
        const bool gx_ok = inner_row & c & (vc[x - 1] != 0.0f) & (vc[x + 1] != 0.0f);
        const bool gy_ok = inner_row & c & (vu[x] != 0.0f) & (vd[x] != 0.0f);
        const bool q = c & has_below & (vc[x + 1] != 0.0f) & (vd[x] != 0.0f) & (vd[x + 1] != 0.0f);
        // Computed everywhere, then selected (built with -fno-trapping-math).
        const float dx = 0.5f * (I[x + 1] - I[x - 1]), dy = 0.5f * (Id[x] - Iu[x]);
        const float gxv = gx_ok ? dx : 0.0f;
        const float gyv = gy_ok ? dy : 0.0f;
        ox[x] = gxv;
        oy[x] = gyv;
        op[4 * x] = I[x];
        op[4 * x + 1] = gxv;
        op[4 * x + 2] = gyv;
        op[4 * x + 3] = q ? 1.0f : 0.0f;
      }
      {
        const int x = w - 1;
        ox[x] = oy[x] = 0.0f;
        op[4 * x] = I[x];
        op[4 * x + 1] = op[4 * x + 2] = op[4 * x + 3] = 0.0f;
      }
    }
  }
}

// Halves normals and intensity over the valid fine pixels of each 2x2 block,
// keeping only blocks whose coarse depth is valid.
void downsampleNormalsIntensity(const cv::Mat& normals, const cv::Mat& intensity,
                                const cv::Mat& coarse_depth, cv::Mat* out_normals,
                                cv::Mat* out_intensity) {
  const int w = coarse_depth.cols, h = coarse_depth.rows;
  *out_normals = cv::Mat(h, w, CV_32FC3, cv::Scalar(kNaN, kNaN, kNaN));
  *out_intensity = cv::Mat::zeros(h, w, CV_32FC1);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    const float* cd = coarse_depth.ptr<float>(y);
    cv::Vec3f* on = out_normals->ptr<cv::Vec3f>(y);
    float* oi = out_intensity->ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      if (!(cd[x] > 0.0f)) continue;
      cv::Vec3f n(0, 0, 0);
      float isum = 0.0f;
      int ni = 0;
      for (int dy = 0; dy < 2; ++dy) {
        const int yy = 2 * y + dy;
        if (yy >= normals.rows) continue;
        const cv::Vec3f* nrow = normals.ptr<cv::Vec3f>(yy);
        const float* irow = intensity.ptr<float>(yy);
        for (int dx = 0; dx < 2; ++dx) {
          const int xx = 2 * x + dx;
          if (xx >= normals.cols || std::isnan(nrow[xx][2])) continue;
          n += nrow[xx];
          isum += irow[xx];
          ++ni;
        }
      }
      if (ni == 0) continue;
      const float len = std::sqrt(n.dot(n));
      if (len < 1e-3f) continue;
      on[x] = n * (1.0f / len);
      oi[x] = isum / ni;
    }
  }
}

}  // namespace

std::vector<PredictionLevel> buildPredictionPyramid(const ModelPrediction& prediction,
                                                    int levels) {
  if (levels < 1) throw std::invalid_argument("buildPredictionPyramid: levels must be >= 1");
  const cv::Size size(prediction.camera.width, prediction.camera.height);
  require(prediction.vertices, CV_32FC3, size, "vertices");
  require(prediction.normals, CV_32FC3, size, "normals");
  require(prediction.intensity, CV_32FC1, size, "intensity");
  require(prediction.depth, CV_32FC1, size, "depth");

  std::vector<PredictionLevel> pyr(levels);
  pyr[0].camera = prediction.camera;
  pyr[0].vertices = prediction.vertices;
  pyr[0].normals = prediction.normals;
  pyr[0].intensity = prediction.intensity;
  cv::Mat depth = prediction.depth;
  for (int l = 1; l < levels; ++l) {
    PredictionLevel& lv = pyr[l];
    lv.camera = prediction.camera.level(l);
    cv::Mat coarse = downsampleDepth(depth);
    lv.vertices = depthToVertexMap(coarse, lv.camera);
    downsampleNormalsIntensity(pyr[l - 1].normals, pyr[l - 1].intensity, coarse, &lv.normals,
                               &lv.intensity);
    // A vertex without a normal is unusable for point-to-plane ICP.
    for (int y = 0; y < coarse.rows; ++y) {
      cv::Vec3f* v = lv.vertices.ptr<cv::Vec3f>(y);
      const cv::Vec3f* n = lv.normals.ptr<cv::Vec3f>(y);
      for (int x = 0; x < coarse.cols; ++x) {
        if (std::isnan(n[x][2])) v[x] = cv::Vec3f(kNaN, kNaN, kNaN);
      }
    }
    depth = coarse;
  }
  for (auto& lv : pyr) {
    computeGradients(lv.intensity, lv.vertices, &lv.grad_x, &lv.grad_y, &lv.photometric);
  }
  return pyr;
}

cv::Mat packPhotometric(const PredictionLevel& level) {
  const cv::Size size = level.vertices.size();
  require(level.vertices, CV_32FC3, size, "vertices", "packPhotometric");
  require(level.intensity, CV_32FC1, size, "intensity", "packPhotometric");
  require(level.grad_x, CV_32FC1, size, "grad_x", "packPhotometric");
  require(level.grad_y, CV_32FC1, size, "grad_y", "packPhotometric");
  const int w = size.width, h = size.height;
  cv::Mat out(h, w, CV_32FC4);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    const float* I = level.intensity.ptr<float>(y);
    const float* gx = level.grad_x.ptr<float>(y);
    const float* gy = level.grad_y.ptr<float>(y);
    const cv::Vec3f* V = level.vertices.ptr<cv::Vec3f>(y);
    const cv::Vec3f* Vd = level.vertices.ptr<cv::Vec3f>(y + 1 < h ? y + 1 : y);
    cv::Vec4f* o = out.ptr<cv::Vec4f>(y);
    for (int x = 0; x < w; ++x) {
      const bool q = x + 1 < w && y + 1 < h && !std::isnan(V[x][2]) && !std::isnan(V[x + 1][2]) &&
                     !std::isnan(Vd[x][2]) && !std::isnan(Vd[x + 1][2]);
      o[x] = cv::Vec4f(I[x], gx[x], gy[x], q ? 1.0f : 0.0f);
    }
  }
  return out;
}

}  // namespace groundfusion
