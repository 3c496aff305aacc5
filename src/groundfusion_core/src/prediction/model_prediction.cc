#include "groundfusion_core/prediction/model_prediction.h"

#include <algorithm>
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
// keeping only blocks whose coarse depth is valid; the coarse vertices of the
// blocks left without a normal become NaN (unusable for point-to-plane ICP).
// Invalid samples add exactly 0 (branch-free, so the rows vectorise): the sums
// are those over the valid samples, in the same order.
void downsampleNormalsIntensity(const cv::Mat& normals, const cv::Mat& intensity,
                                const cv::Mat& coarse_depth, cv::Mat* out_normals,
                                cv::Mat* out_intensity, cv::Mat* coarse_vertices) {
  const int w = coarse_depth.cols, h = coarse_depth.rows;
  out_normals->create(h, w, CV_32FC3);
  out_intensity->create(h, w, CV_32FC1);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    const float* cd = coarse_depth.ptr<float>(y);
    float* on = out_normals->ptr<float>(y);
    float* oi = out_intensity->ptr<float>(y);
    float* ov = coarse_vertices->ptr<float>(y);
    const int y0 = 2 * y, y1 = std::min(2 * y + 1, normals.rows - 1);
    const bool has_y1 = 2 * y + 1 < normals.rows;
    const float* n0 = normals.ptr<float>(y0);
    const float* n1 = normals.ptr<float>(y1);
    const float* i0 = intensity.ptr<float>(y0);
    const float* i1 = intensity.ptr<float>(y1);
    // Blocks with both columns inside the image, then an odd last column.
    const int full = std::min(w, normals.cols / 2);
#pragma omp simd
    for (int x = 0; x < full; ++x) {
      const int a = 2 * x, b = 2 * x + 1;
      const bool oa = n0[3 * a + 2] == n0[3 * a + 2], ob = n0[3 * b + 2] == n0[3 * b + 2];
      const bool oc = has_y1 & (n1[3 * a + 2] == n1[3 * a + 2]);
      const bool od = has_y1 & (n1[3 * b + 2] == n1[3 * b + 2]);
      float n[3];
      for (int c = 0; c < 3; ++c) {
        n[c] = (((oa ? n0[3 * a + c] : 0.0f) + (ob ? n0[3 * b + c] : 0.0f)) + (oc ? n1[3 * a + c] : 0.0f)) +
               (od ? n1[3 * b + c] : 0.0f);
      }
      const float isum = (((oa ? i0[a] : 0.0f) + (ob ? i0[b] : 0.0f)) + (oc ? i1[a] : 0.0f)) + (od ? i1[b] : 0.0f);
      const float cnt = (oa ? 1.0f : 0.0f) + (ob ? 1.0f : 0.0f) + (oc ? 1.0f : 0.0f) + (od ? 1.0f : 0.0f);
      const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      const bool ok = (cd[x] > 0.0f) & (cnt > 0.0f) & (len >= 1e-3f);
      const float il = ok ? 1.0f / len : 0.0f;
      for (int c = 0; c < 3; ++c) on[3 * x + c] = ok ? n[c] * il : kNaN;
      oi[x] = ok ? isum / cnt : 0.0f;
      for (int c = 0; c < 3; ++c) ov[3 * x + c] = ok ? ov[3 * x + c] : kNaN;
    }
    for (int x = full; x < w; ++x) {  // an odd last column: one or two samples
      const int a = 2 * x;
      const bool oa = n0[3 * a + 2] == n0[3 * a + 2];
      const bool oc = has_y1 & (n1[3 * a + 2] == n1[3 * a + 2]);
      float n[3];
      for (int c = 0; c < 3; ++c) n[c] = (oa ? n0[3 * a + c] : 0.0f) + (oc ? n1[3 * a + c] : 0.0f);
      const float isum = (oa ? i0[a] : 0.0f) + (oc ? i1[a] : 0.0f);
      const float cnt = (oa ? 1.0f : 0.0f) + (oc ? 1.0f : 0.0f);
      const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      const bool ok = cd[x] > 0.0f && cnt > 0.0f && len >= 1e-3f;
      const float il = ok ? 1.0f / len : 0.0f;
      for (int c = 0; c < 3; ++c) on[3 * x + c] = ok ? n[c] * il : kNaN;
      oi[x] = ok ? isum / cnt : 0.0f;
      if (!ok) ov[3 * x] = ov[3 * x + 1] = ov[3 * x + 2] = kNaN;
    }
  }
}

}  // namespace

std::vector<PredictionLevel> buildPredictionPyramid(const ModelPrediction& prediction,
                                                    int levels) {
  if (levels < 1) throw std::invalid_argument("buildPredictionPyramid: levels must be >= 1");
  const int r = prediction.render_level;
  if (r < 0 || r >= levels) {
    throw std::invalid_argument("buildPredictionPyramid: render_level " + std::to_string(r) +
                                " must be in [0, levels - 1] (levels " + std::to_string(levels) +
                                ")");
  }
  const PinholeCamera rcam = prediction.renderCamera();
  const cv::Size size(rcam.width, rcam.height);
  require(prediction.vertices, CV_32FC3, size, "vertices");
  require(prediction.normals, CV_32FC3, size, "normals");
  require(prediction.intensity, CV_32FC1, size, "intensity");
  require(prediction.depth, CV_32FC1, size, "depth");

  std::vector<PredictionLevel> pyr(levels);
  pyr[r].camera = rcam;
  pyr[r].vertices = prediction.vertices;
  pyr[r].normals = prediction.normals;
  pyr[r].intensity = prediction.intensity;
  cv::Mat depth = prediction.depth;
  for (int l = r + 1; l < levels; ++l) {
    PredictionLevel& lv = pyr[l];
    lv.camera = prediction.camera.level(l);
    cv::Mat coarse = downsampleDepth(depth);
    lv.vertices = depthToVertexMap(coarse, lv.camera);
    downsampleNormalsIntensity(pyr[l - 1].normals, pyr[l - 1].intensity, coarse, &lv.normals,
                               &lv.intensity, &lv.vertices);
    depth = coarse;
  }
  for (int l = r; l < levels; ++l) {
    PredictionLevel& lv = pyr[l];
    computeGradients(lv.intensity, lv.vertices, &lv.grad_x, &lv.grad_y, &lv.photometric);
  }
  for (int l = 0; l < r; ++l) pyr[l] = pyr[r];  // shares the rendered level's images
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
