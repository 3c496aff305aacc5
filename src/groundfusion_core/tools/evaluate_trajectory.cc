// evaluate_trajectory: ATE and RPE of an estimated trajectory against a
// reference, both TUM trajectory files (`timestamp tx ty tz qx qy qz qw`).
// Same definitions as evo_ape / evo_rpe (see eval/trajectory_eval.h).
//
//   evaluate_trajectory GT EST [--max-dt S] [--offset S] [--evo-association]
//                       [--no-align | --sim3]
//                       [--rpe-delta N] [--rpe-unit frames|seconds|meters]
//                       [--rpe-all-pairs] [--rpe-pairs-from-estimate] [--no-rpe]
//                       [--save-aligned FILE]
//
// Exit status: 0 on success, 1 for unreadable or unusable trajectories, 2 for
// bad command-line arguments.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "groundfusion_core/eval/trajectory_eval.h"
#include "groundfusion_core/io/trajectory_io.h"

namespace {

using groundfusion::AlignmentType;
using groundfusion::AssociatedTrajectories;
using groundfusion::AteResult;
using groundfusion::DatasetError;
using groundfusion::ErrorStatistics;
using groundfusion::RpeResult;
using groundfusion::SE3;
using groundfusion::Sim3Transform;
using groundfusion::StampedPose;

constexpr char kUsage[] =
    "usage: evaluate_trajectory GT EST [options]\n"
    "  GT, EST                    TUM trajectory files 'timestamp tx ty tz qx qy qz qw'\n"
    "  --max-dt S                 max timestamp difference for association (default 0.01 s)\n"
    "  --offset S                 add S seconds to the estimate's timestamps (default 0)\n"
    "  --evo-association          nearest-neighbour association exactly as evo (may reuse\n"
    "                             poses of the longer trajectory); default is one-to-one\n"
    "  --no-align                 no alignment (default: SE(3) Umeyama of EST onto GT)\n"
    "  --sim3                     Sim(3) alignment (also corrects the scale)\n"
    "  --rpe-delta N              RPE pose distance (default 1)\n"
    "  --rpe-unit U               frames | seconds | meters (default frames)\n"
    "  --rpe-all-pairs            a pair at every pose (default: consecutive pairs, as evo)\n"
    "  --rpe-pairs-from-estimate  measure the delta on EST instead of GT\n"
    "  --no-rpe                   skip the RPE\n"
    "  --save-aligned FILE        write EST after alignment (TUM format)\n";

struct Options {
  std::string gt_path;
  std::string est_path;
  groundfusion::AssociationConfig association;
  groundfusion::AteConfig ate;
  groundfusion::RpeConfig rpe;
  bool run_rpe = true;
  std::string save_aligned;
};

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

double parseNumber(const std::string& option, const char* text) {
  const char* end = text + std::strlen(text);
  double v = 0.0;
  const auto r = std::from_chars(text, end, v);
  if (r.ec != std::errc() || r.ptr != end || !std::isfinite(v)) {
    throw UsageError(option + " expects a number, got '" + text + "'");
  }
  return v;
}

Options parseArgs(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  bool no_align = false, sim3 = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) throw UsageError(a + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else if (a == "--max-dt") {
      o.association.max_dt_s = parseNumber(a, value());
      if (o.association.max_dt_s < 0.0) throw UsageError("--max-dt must be >= 0");
    } else if (a == "--offset") {
      o.association.offset_s = parseNumber(a, value());
    } else if (a == "--evo-association") {
      o.association.one_to_one = false;
    } else if (a == "--no-align") {
      no_align = true;
    } else if (a == "--sim3") {
      sim3 = true;
    } else if (a == "--rpe-delta") {
      o.rpe.delta = parseNumber(a, value());
    } else if (a == "--rpe-unit") {
      try {
        o.rpe.delta_unit = groundfusion::parseRpeDeltaUnit(value());
      } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--rpe-unit: ") + e.what());
      }
    } else if (a == "--rpe-all-pairs") {
      o.rpe.all_pairs = true;
    } else if (a == "--rpe-pairs-from-estimate") {
      o.rpe.pairs_from_reference = false;
    } else if (a == "--no-rpe") {
      o.run_rpe = false;
    } else if (a == "--save-aligned") {
      o.save_aligned = value();
    } else if (a.size() > 1 && a[0] == '-') {
      throw UsageError("unknown option " + a);
    } else {
      positional.push_back(a);
    }
  }
  if (positional.size() != 2) {
    throw UsageError("expected 2 trajectory files (GT EST), got " +
                     std::to_string(positional.size()));
  }
  if (no_align && sim3) throw UsageError("--no-align and --sim3 exclude each other");
  o.gt_path = positional[0];
  o.est_path = positional[1];
  o.ate.alignment = no_align ? AlignmentType::kNone
                    : sim3   ? AlignmentType::kSim3
                             : AlignmentType::kSE3;
  if (o.rpe.delta_unit == groundfusion::RpeDeltaUnit::kFrames &&
      (o.rpe.delta < 1.0 || o.rpe.delta != std::floor(o.rpe.delta))) {
    throw UsageError("--rpe-delta in frames must be a positive integer");
  }
  if (!(o.rpe.delta > 0.0)) throw UsageError("--rpe-delta must be > 0");
  return o;
}

void printStats(const char* label, const char* unit, const ErrorStatistics& s, double factor,
                const char* format) {
  std::printf("%-20s [%s]%*s", label, unit, static_cast<int>(4 - std::strlen(unit)), "");
  const std::pair<const char*, double> fields[] = {{"rmse", s.rmse},     {"mean", s.mean},
                                                   {"median", s.median}, {"std", s.stddev},
                                                   {"min", s.min},       {"max", s.max}};
  for (const auto& [name, v] : fields) {
    std::printf("  %s ", name);
    std::printf(format, v * factor);
  }
  std::printf("\n");
}

void describe(const char* role, const std::string& path,
              const std::vector<groundfusion::StampedPose>& poses) {
  std::printf("%-11s %s (%zu poses, t %.6f .. %.6f s)\n", role, path.c_str(), poses.size(),
              poses.front().t, poses.back().t);
}

int run(const Options& o) {
  namespace gf = groundfusion;
  const std::vector<StampedPose> gt = gf::readTrajectoryTum(o.gt_path);
  const std::vector<StampedPose> est = gf::readTrajectoryTum(o.est_path);
  if (gt.empty()) throw DatasetError(o.gt_path, "no poses in the file");
  if (est.empty()) throw DatasetError(o.est_path, "no poses in the file");
  describe("reference", o.gt_path, gt);
  describe("estimate", o.est_path, est);

  const AssociatedTrajectories assoc = gf::associateTrajectories(gt, est, o.association);
  std::printf("associated  %zu poses (max dt %g s, offset %g s, %s)\n", assoc.size(),
              o.association.max_dt_s, o.association.offset_s,
              o.association.one_to_one ? "one-to-one" : "evo nearest");
  if (assoc.size() == 0) {
    std::fprintf(stderr,
                 "error: no pose of %s is within %g s of a pose of %s "
                 "(check the time bases, --offset and --max-dt)\n",
                 o.est_path.c_str(), o.association.max_dt_s, o.gt_path.c_str());
    return 1;
  }
  if (o.ate.alignment != AlignmentType::kNone && assoc.size() < 3) {
    std::fprintf(stderr, "error: alignment needs at least 3 associated poses, got %zu\n",
                 assoc.size());
    return 1;
  }

  const AteResult ate = gf::computeAte(assoc, o.ate);
  const Sim3Transform& A = ate.alignment;
  std::printf("alignment   %s: scale %.9g, translation %.6f m, rotation %.6f deg\n",
              gf::toString(o.ate.alignment).c_str(), A.scale, A.t.norm(),
              SE3(A.R, A.t).angle() * 180.0 / M_PI);
  std::printf("\n");
  printStats("ATE translation", "m", ate.translation_m, 1.0, "%.9f");
  printStats("ATE translation", "cm", ate.translation_m, 100.0, "%.4f");
  printStats("ATE rotation", "deg", ate.rotation_deg, 1.0, "%.9f");

  if (o.run_rpe) {
    // The RPE is invariant to a rigid alignment; a Sim(3) one rescales the estimate.
    const std::vector<StampedPose> est_aligned = gf::applyTransform(A, assoc.estimate);
    const RpeResult rpe = gf::computeRpe(assoc.reference, est_aligned, o.rpe);
    std::printf("\nRPE pairs            %zu (delta %g %s, %s, measured on the %s)\n",
                rpe.pairs.size(), o.rpe.delta, gf::toString(o.rpe.delta_unit).c_str(),
                o.rpe.all_pairs ? "all pairs" : "consecutive pairs",
                o.rpe.pairs_from_reference ? "reference" : "estimate");
    printStats("RPE translation", "m", rpe.translation_m, 1.0, "%.9f");
    printStats("RPE translation", "cm", rpe.translation_m, 100.0, "%.4f");
    printStats("RPE rotation", "deg", rpe.rotation_deg, 1.0, "%.9f");
    if (rpe.drift_percent.count > 0) {
      printStats("RPE drift", "%", rpe.drift_percent, 1.0, "%.4f");
    } else {
      std::printf("RPE drift            n/a (the reference does not move within the pairs)\n");
    }
  }

  if (!o.save_aligned.empty()) {
    gf::writeTrajectoryTum(o.save_aligned, gf::applyTransform(A, est),
                           "estimate " + o.est_path + " aligned onto " + o.gt_path + " (" +
                               gf::toString(o.ate.alignment) + ")");
    std::printf("\nwrote aligned estimate to %s\n", o.save_aligned.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  try {
    options = parseArgs(argc, argv);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "evaluate_trajectory: %s\n\n%s", e.what(), kUsage);
    return 2;
  }
  try {
    return run(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "evaluate_trajectory: error: %s\n", e.what());
    return 1;
  }
}
