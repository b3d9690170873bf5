// exclone convert IN OUT [--fill-gaps N]: converts a marker recording
// between C3D, TRC and CSV (formats from the extensions), optionally
// filling gaps of up to N frames first.
#include "exclone/capture/gap_filling.h"
#include "exclone/capture/recording_io.h"
#include "exclone/core/errors.h"

#include <iostream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {

struct ConvertOptions {
  std::string input;
  std::string output;
  int fill_gaps = 0;  ///< longest gap filled, frames (0 = none)
  capture::RecordingReadOptions read;
};

/// Reads, optionally fills gaps, writes; reports to `out`.
int RunConvertImpl(const ConvertOptions& options, std::ostream& out) {
  if (!capture::FormatFromPath(options.output)) {
    throw InvalidInputError("output '" + options.output +
                            "' must end in .c3d, .trc or .csv");
  }
  capture::RecordingReadResult r =
      capture::ReadRecording(options.input, options.read);
  if (options.fill_gaps > 0) {
    capture::GapFillOptions gap;
    gap.max_gap_frames = options.fill_gaps;
    const capture::GapFillSummary s = capture::FillGaps(gap, &r.sequence);
    out << "gap filling (max " << options.fill_gaps
        << " frames): " << s.BriefReport() << "\n";
  }
  capture::WriteRecording(options.output, r.sequence);
  out << "wrote " << options.output << ": " << r.sequence.num_frames()
      << " frames, " << r.sequence.num_markers() << " markers, "
      << r.sequence.analog.num_channels() << " analog channels\n";
  return 0;
}

namespace {

int RunConvert(int argc, char** argv) {
  CLI::App app(
      "Convert a marker recording between C3D, TRC and CSV "
      "(formats from the file extensions)");
  ConvertOptions options;
  app.add_option("IN", options.input, "input .c3d, .trc or .csv")->required();
  app.add_option("OUT", options.output, "output .c3d, .trc or .csv")
      ->required();
  app.add_option("--fill-gaps", options.fill_gaps,
                 "fill gaps of at most N frames (cubic Hermite)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--rate", options.read.csv.frame_rate,
                 "frame rate of a CSV input without one (Hz)");
  app.add_option("--units", options.read.csv.units,
                 "units of a CSV input (mm, cm, m, in)");
  app.add_option("--scale-to-mm", options.read.csv.scale_to_mm,
                 "multiply CSV input coordinates by this to get mm");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  return RunConvertImpl(options, std::cout);
}

EXCLONE_REGISTER_COMMAND("convert",
                         "convert marker recordings between C3D, TRC and CSV",
                         RunConvert);

}  // namespace
}  // namespace exclone::cli
