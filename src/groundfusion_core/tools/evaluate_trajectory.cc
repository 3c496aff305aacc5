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
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "groundfusion_core/eval/trajectory_eval.h"
#include "groundfusion_core/io/command_line.h"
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
using groundfusion::UsageError;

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

Options parseArgs(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  bool no_align = false, sim3 = false;
  groundfusion::CommandLine cli("evaluate_trajectory", kUsage);
  cli.nonNegative("--max-dt", &o.association.max_dt_s)
      .number("--offset", &o.association.offset_s)
      .flag("--evo-association", &o.association.one_to_one, false)
      .flag("--no-align", &no_align)
      .flag("--sim3", &sim3)
      .number("--rpe-delta", &o.rpe.delta)
      .option("--rpe-unit",
              [&](const std::string& v) { o.rpe.delta_unit = groundfusion::parseRpeDeltaUnit(v); })
      .flag("--rpe-all-pairs", &o.rpe.all_pairs)
      .flag("--rpe-pairs-from-estimate", &o.rpe.pairs_from_reference, false)
      .flag("--no-rpe", &o.run_rpe, false)
      .string("--save-aligned", &o.save_aligned)
      .positionals(&positional, 2, 2, "2 trajectory files (GT EST)");
  cli.parse(argc, argv);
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
  return groundfusion::runTool("evaluate_trajectory", kUsage,
                               [&] { return run(parseArgs(argc, argv)); });
}
