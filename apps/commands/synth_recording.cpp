// exclone synth recording: markers on a built-in head through a scripted
// performance, written as a recording (C3D/TRC/CSV by extension) with the
// ground truth (dense PC2, marker map, head poses, weights) beside it.
#include "exclone/capture/recording_io.h"
#include "exclone/synth/procedural_head.h"
#include "exclone/synth/synthetic_recording.h"

#include <iostream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {
namespace {

int RunSynthRecording(int argc, char** argv) {
  CLI::App app(
      "Record markers on a built-in procedural head through a "
      "scripted performance (with head motion, noise, dropouts) and "
      "write the ground truth beside the recording");
  std::string style = "human", tessellation = "regular", layout_path,
              performance_path, out, truth;
  synth::HeadOptions head_options;
  synth::RecordingOptions options;
  app.add_option("--head", style, "human | big-ears | wide-mouth | long-snout")
      ->capture_default_str();
  app.add_option("--tessellation", tessellation, "regular | jittered")
      ->capture_default_str();
  app.add_option("--resolution", head_options.resolution,
                 "grid points around the head")
      ->capture_default_str();
  app.add_option("--layout", layout_path,
                 "marker layout JSON (default: 40 face + 5 rigid markers)");
  app.add_option("--performance", performance_path,
                 "performance JSON (default: a 4 s, 60 Hz expression tour)");
  app.add_option("--noise", options.noise_mm, "marker noise σ in mm")
      ->capture_default_str();
  app.add_option("--dropout", options.dropout_fraction,
                 "fraction of missing samples (bursts)")
      ->capture_default_str();
  app.add_option("--dropout-frames", options.dropout_mean_frames,
                 "mean dropout burst length in frames")
      ->capture_default_str();
  app.add_option("--seed", options.seed, "seed of noise and dropouts")
      ->capture_default_str();
  app.add_option("--out", out, "recording to write (.c3d, .trc or .csv)")
      ->required();
  app.add_option("--truth", truth,
                 "folder for the ground truth (default: <out>_truth)");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;

  std::string why;
  if (!options.Check(&why)) {
    std::cerr << "exclone synth recording: " << why << "\n";
    return 2;
  }
  head_options.style = synth::ParseStyle(style);
  head_options.tessellation = synth::ParseTessellation(tessellation);
  const synth::SynthHead head = synth::MakeHead(head_options);
  const synth::MarkerLayout layout =
      layout_path.empty() ? synth::DefaultMarkerLayout(head.style)
                          : synth::ReadMarkerLayout(layout_path, head.style);
  const synth::Performance performance =
      performance_path.empty() ? synth::DefaultPerformance()
                               : synth::ReadPerformance(performance_path);
  const synth::SyntheticRecording rec =
      synth::MakeRecording(head, layout, performance, options);
  capture::WriteRecording(out, rec.markers);
  std::filesystem::path truth_dir = truth;
  if (truth.empty()) {
    truth_dir = std::filesystem::path(out);
    truth_dir.replace_extension();
    truth_dir += "_truth";
  }
  const auto files = synth::WriteRecordingTruth(truth_dir, head, rec);
  std::cout << "recording: " << rec.markers.num_markers() << " markers ("
            << layout.num_rigid() << " rigid), " << rec.markers.num_frames()
            << " frames at " << rec.markers.frame_rate << " Hz, "
            << rec.markers.InvalidSampleCount() << " missing samples, noise "
            << options.noise_mm << " mm\n";
  std::cout << "wrote " << out << "\n";
  for (const auto& f : files) std::cout << "wrote " << f.string() << "\n";
  return 0;
}

EXCLONE_REGISTER_COMMAND("synth recording",
                         "record markers on a built-in head with ground truth",
                         RunSynthRecording);

}  // namespace
}  // namespace exclone::cli
