// exclone controls: the paper's §5 expression controls on a point cache.
#include "exclone/interchange/jobs.h"

#include <iostream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {
namespace {

int RunControls(int argc, char** argv) {
  CLI::App app(
      "Expression controls on an animation: mix, intensity (global "
      "and per region), zero-phase low-pass, speed; in that order");
  interchange::ControlsJob job;
  std::vector<std::string> regions, mixes;
  app.add_option("--mesh", job.mesh, "neutral mesh")->required();
  app.add_option("--animation", job.animation, "animation (.pc2/.mdd)")
      ->required();
  app.add_option("--fps", job.frame_rate, "frame rate of a .pc2")
      ->capture_default_str();
  app.add_option("--mix", mixes,
                 "B.pc2=W: add W × the motion of another animation");
  app.add_option("--intensity", job.intensity, "global gain on the motion")
      ->capture_default_str();
  app.add_option("--region", regions, "NAME=GAIN, e.g. mouth=0.5");
  app.add_option("--regions", job.regions_json,
                 "JSON regions {\"regions\": {name: {vertices|weights}}}");
  app.add_option("--landmarks", job.landmarks_json,
                 "landmarks.json: default regions brows, eyes, nose, mouth, "
                 "jaw");
  app.add_option("--lowpass", job.lowpass_hz,
                 "zero-phase Butterworth cutoff in Hz (0: off)")
      ->capture_default_str();
  app.add_option("--lowpass-order", job.lowpass_order, "Butterworth order")
      ->capture_default_str();
  app.add_option("--speed", job.speed,
                 "time remapping factor (0.5: half "
                 "speed, twice the frames)")
      ->capture_default_str();
  app.add_option("--out", job.out, "B.pc2 | B.mdd")->required();
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  const auto split = [](const std::string& s, std::string* k, double* v) {
    const auto eq = s.rfind('=');
    if (eq == std::string::npos || eq == 0) return false;
    *k = s.substr(0, eq);
    try {
      size_t used = 0;
      *v = std::stod(s.substr(eq + 1), &used);
      return used == s.size() - eq - 1;
    } catch (const std::exception&) {
      return false;
    }
  };
  for (const auto& r : regions) {
    std::string k;
    double v;
    if (!split(r, &k, &v)) {
      std::cerr << "exclone controls: --region needs NAME=GAIN (got " << r
                << ")\n";
      return 2;
    }
    job.region_gains[k] = v;
  }
  for (const auto& m : mixes) {
    std::string k;
    double v;
    if (!split(m, &k, &v)) {
      std::cerr << "exclone controls: --mix needs FILE=WEIGHT (got " << m
                << ")\n";
      return 2;
    }
    job.mix.emplace_back(k, v);
  }
  const auto s = interchange::RunControlsJob(job);
  std::cout << s.num_vertices << " vertices, " << s.frames_in << " -> "
            << s.frames_out << " frames";
  for (const auto& step : s.steps) std::cout << "; " << step;
  std::cout << "\nwrote " << job.out.string() << "\n";
  return 0;
}

EXCLONE_REGISTER_COMMAND("controls",
                         "expression controls: intensity, regions, mixing, "
                         "low-pass, speed",
                         RunControls);

}  // namespace
}  // namespace exclone::cli
