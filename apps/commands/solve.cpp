// exclone solve --recording R --source S --map MAP.json --out DIR: solves
// every frame of a take onto the source face (solve/take.h) and writes
//   DIR/animation.pc2       dense source animation (head-stabilised)
//   DIR/obj/frame_NNNN.obj  the same as OBJs (--obj)
//   DIR/head_pose.csv/.json capture_from_head per frame
//   DIR/summary.json        per-frame marker RMS, rejections, timing
//   DIR/weights.csv         blendshape weights per frame (--blendshapes)
#include <filesystem>
#include <iostream>
#include <memory>
#include <vector>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/capture/recording_io.h"
#include "exclone/core/animation.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/solve/take.h"

namespace exclone::cli {

struct SolveCommandOptions {
  std::string recording, source, map, out;
  bool obj = false;
  double lambda = -1;  ///< ≥ 0: fixed λ (no GCV)
  std::string loss = "huber";
  double loss_scale_mm = 2.0;
  double temporal = 0.0;
  std::string interpolation = "thin-shell";
  int neutral_frame = -1;
  /// Folder of source blendshape OBJs (source vertex order): the
  /// blendshape layer (empty: off).
  std::string blendshapes;
  std::vector<double> blendshape_bounds = {0.0, 1.0};
  double blendshape_prior = 0.01;  ///< α (mm²)
  double blendshape_temporal = 0.0;  ///< μ (mm²)
  int flip_repair_rings = solve::SolveTakeOptions{}.flip_repair_rings;
  bool progress = true;
};

int RunSolveImpl(const SolveCommandOptions& o) {
  namespace fs = std::filesystem;
  const capture::RecordingReadResult rec = capture::ReadRecording(o.recording);
  for (const std::string& w : rec.warnings) std::cerr << "warning: " << w << "\n";
  const Mesh source = ReadMesh(o.source);
  const solve::MarkerMap map = solve::ReadMarkerMap(o.map);
  solve::SolveTakeOptions so;
  if (o.lambda >= 0) {
    so.gcv = false;
    so.fit.regularization = o.lambda;
  }
  if (o.loss == "huber") so.fit.loss = solve::RobustLoss::kHuber;
  else if (o.loss == "cauchy") so.fit.loss = solve::RobustLoss::kCauchy;
  else if (o.loss == "none") so.fit.loss = solve::RobustLoss::kNone;
  else throw InvalidInputError("--loss must be huber, cauchy or none");
  so.fit.loss_scale_mm = o.loss_scale_mm;
  so.fit.temporal_weight = o.temporal;
  if (o.interpolation == "thin-shell") {
    so.fit.interpolation = solve::Interpolation::kBiharmonic;
  } else if (o.interpolation == "rbf-surface") {
    so.fit.interpolation = solve::Interpolation::kRbf;
  } else if (o.interpolation == "rbf-euclidean") {
    so.fit.interpolation = solve::Interpolation::kRbf;
    so.fit.distance = solve::KernelDistance::kEuclidean;
  } else {
    throw InvalidInputError(
        "--interpolation must be thin-shell, rbf-surface or rbf-euclidean");
  }
  so.neutral_frame = o.neutral_frame;
  so.flip_repair_rings = o.flip_repair_rings;
  if (!o.blendshapes.empty()) {
    so.blendshapes = std::make_shared<const BlendshapeSet>(
        ReadBlendshapeFolder(o.blendshapes, source.positions));
    if (o.blendshape_bounds.size() != 2) {
      throw InvalidInputError("--blendshape-bounds needs two values: lower upper");
    }
    so.blendshape_fit.lower_bound = o.blendshape_bounds[0];
    so.blendshape_fit.upper_bound = o.blendshape_bounds[1];
    so.blendshape_fit.regularization = o.blendshape_prior;
    so.blendshape_fit.temporal_weight = o.blendshape_temporal;
    so.blendshape_fit.loss = so.fit.loss;
    so.blendshape_fit.loss_scale_mm = so.fit.loss_scale_mm;
  }
  ProgressBar bar("solve", /*force=*/false);
  if (o.progress) so.progress = bar.Callback();
  const solve::TakeSolution sol = solve::SolveTake(rec.sequence, source, map, so);
  bar.Finish();

  const fs::path dir(o.out);
  WritePc2(dir / "animation.pc2", sol.animation);
  if (o.obj) WriteObjSequence(dir / "obj", "frame_", source.topology, sol.animation);
  solve::WritePoseTrackCsv(dir / "head_pose.csv", sol.head);
  solve::WritePoseTrackJson(dir / "head_pose.json", sol.head);
  if (!sol.shape_names.empty()) solve::WriteWeightsCsv(dir / "weights.csv", sol);
  const std::string summary = solve::TakeSummaryJson(sol);
  WriteFileAtomically(dir / "summary.json",
                      [&](std::ostream& os) { os << summary; }, false);
  for (const std::string& w : sol.warnings) std::cerr << "warning: " << w << "\n";
  double sum2 = 0;
  int n = 0;
  for (const auto& f : sol.frames) {
    if (f.solved) {
      sum2 += f.rms_residual_mm * f.rms_residual_mm;
      ++n;
    }
  }
  std::cout << sol.frames.size() << " frames, " << sol.labels.size()
            << " face markers, neutral frame " << sol.neutral_frame
            << ", lambda " << sol.regularization << "\n"
            << "marker RMS residual " << (n ? std::sqrt(sum2 / n) : 0.0)
            << " mm, head residual RMS " << sol.head.rms_residual_mm
            << " mm (max " << sol.head.max_residual_mm << ")\n"
            << sol.num_unsolved_frames << " frames without enough markers, "
            << sol.num_rejections << " rejected samples, " << sol.num_outliers
            << " outliers dropped, "
            << sol.num_frames_with_flips << " frames with flipped triangles ("
            << sol.num_frames_with_flips_before_repair << " before the repair, "
            << sol.num_frames_with_turns << " with triangles turned > 90°)\n"
            << "setup " << sol.setup_seconds << " s, solve " << sol.solve_seconds
            << " s (" << sol.frames.size() / std::max(sol.solve_seconds, 1e-9)
            << " frames/s)\n";
  if (!sol.shape_names.empty()) {
    std::cout << sol.shape_names.size() << " blendshapes ("
              << sol.unobserved_shapes.size()
              << " seen by no marker), basis residual RMS "
              << sol.basis_rms_residual_mm << " mm\n";
  }
  std::cout << "wrote " << dir.string() << "\n";
  return 0;
}

namespace {

int RunSolve(int argc, char** argv) {
  CLI::App app("Solve a take onto the source face (head-stabilised dense "
               "animation, head pose track, summary)");
  SolveCommandOptions o;
  app.add_option("--recording", o.recording, "C3D, TRC or CSV recording")
      ->required()->check(CLI::ExistingFile);
  app.add_option("--source", o.source, "source face mesh (OBJ/PLY)")
      ->required()->check(CLI::ExistingFile);
  app.add_option("--map", o.map, "marker map JSON (exclone bind)")
      ->required()->check(CLI::ExistingFile);
  app.add_option("--out", o.out, "output folder")->required();
  app.add_flag("--obj", o.obj, "also write an OBJ sequence");
  app.add_option("--lambda", o.lambda, "fixed smoothness weight (default: GCV)");
  app.add_option("--loss", o.loss, "huber, cauchy or none");
  app.add_option("--loss-scale", o.loss_scale_mm, "robust loss scale (mm)");
  app.add_option("--temporal", o.temporal, "temporal weight (0: off)");
  app.add_option("--interpolation", o.interpolation,
                 "thin-shell, rbf-surface or rbf-euclidean");
  app.add_option("--neutral-frame", o.neutral_frame, "neutral frame (0-based)");
  app.add_option("--blendshapes", o.blendshapes,
                 "folder of source blendshape OBJs (source vertex order): fit "
                 "their weights per frame first (written to weights.csv), the "
                 "thin shell fits the rest (default: off)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--blendshape-bounds", o.blendshape_bounds,
                 "lower and upper bound of every weight (default 0 1)")
      ->expected(2);
  app.add_option("--blendshape-prior", o.blendshape_prior,
                 "weight prior alpha (mm^2, >= 0; default 0.01)");
  app.add_option("--blendshape-temporal", o.blendshape_temporal,
                 "weight temporal term mu (mm^2, >= 0; default 0: off)");
  app.add_option("--flip-repair-rings", o.flip_repair_rings,
                 "repair triangles the fit turns inside out by relaxing up to "
                 "this many rings around them (0: off)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  return RunSolveImpl(o);
}

EXCLONE_REGISTER_COMMAND("solve", "solve a recorded take onto the source face",
                         RunSolve);

}  // namespace
}  // namespace exclone::cli
