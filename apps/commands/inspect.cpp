// exclone inspect RECORDING [--json]: what a marker recording holds —
// format, manufacturer, processor and storage (C3D), frames, rates, units,
// markers with valid-frame counts and gaps, analog channels, events and the
// reader's warnings.
#include "exclone/capture/gap_filling.h"
#include "exclone/capture/recording_io.h"

#include <cmath>
#include <iomanip>
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"
#include <nlohmann/json.hpp>

namespace exclone::cli {

struct InspectOptions {
  std::string recording;
  bool json = false;
  capture::RecordingReadOptions read;
};

namespace {

std::string Meta(const MarkerSequence& s, const std::string& key) {
  auto it = s.metadata.find(key);
  return it == s.metadata.end() ? "" : it->second;
}

nlohmann::json OrNull(const std::string& s) {
  return s.empty() ? nlohmann::json() : nlohmann::json(s);
}

}  // namespace

/// Builds the JSON description of a recording (the --json output).
nlohmann::json InspectRecording(const capture::RecordingReadResult& r) {
  const MarkerSequence& s = r.sequence;
  nlohmann::json j;
  j["format"] = capture::ToString(r.format);
  j["frames"] = s.num_frames();
  j["first_frame"] = s.first_frame;
  j["point_rate"] = s.frame_rate;
  j["points"] = s.num_markers();
  j["labels"] = s.labels;
  j["units"] = Meta(s, "units").empty() ? "mm" : Meta(s, "units");
  j["processor"] = OrNull(Meta(s, "processor"));
  j["storage"] = OrNull(Meta(s, "storage"));
  j["manufacturer"] = OrNull(Meta(s, "manufacturer"));
  j["software"] = OrNull(Meta(s, "software"));
  j["software_version"] = OrNull(Meta(s, "software_version"));
  j["analog_channels"] = s.analog.num_channels();
  j["analog_rate"] = s.analog.rate;
  j["analog_samples"] = s.analog.num_samples();
  j["analog_labels"] = s.analog.labels;
  j["invalid_samples"] = s.InvalidSampleCount();
  nlohmann::json events = nlohmann::json::array();
  for (const MarkerEvent& e : s.events)
    events.push_back(
        {{"label", e.label}, {"context", e.context}, {"time", e.time}});
  j["events"] = events;
  nlohmann::json markers = nlohmann::json::array();
  for (int k = 0; k < s.num_markers(); ++k) {
    const auto gaps = capture::FindGaps(s, MarkerId(k));
    int longest = 0;
    for (const auto& g : gaps) longest = std::max(longest, g.length);
    markers.push_back({{"label", s.labels[k]},
                       {"valid_frames", s.ValidCount(MarkerId(k))},
                       {"gaps", gaps.size()},
                       {"longest_gap", longest}});
  }
  j["markers"] = markers;
  if (r.c3d) {
    j["declared_frames"] = r.c3d->declared_frames;
    j["point_scale"] = r.c3d->point_scale;
    nlohmann::json groups = nlohmann::json::array();
    for (const auto& g : r.c3d->parameters.groups) {
      nlohmann::json params = nlohmann::json::array();
      for (const auto& p : g.parameters) params.push_back(p.name);
      groups.push_back(
          {{"name", g.name}, {"id", g.id}, {"parameters", params}});
    }
    j["groups"] = groups;
  }
  j["warnings"] = r.warnings;
  return j;
}

/// Prints the text or JSON report of `options.recording` to `out`.
int RunInspectImpl(const InspectOptions& options, std::ostream& out) {
  const capture::RecordingReadResult r =
      capture::ReadRecording(options.recording, options.read);
  const nlohmann::json j = InspectRecording(r);
  if (options.json) {
    out << j.dump(2) << "\n";
    return 0;
  }
  const MarkerSequence& s = r.sequence;
  out << options.recording << "\n";
  out << "  format        " << j["format"].get<std::string>();
  if (r.c3d)
    out << " (" << Meta(s, "processor") << ", " << Meta(s, "storage")
        << " storage, POINT:SCALE " << r.c3d->point_scale << ")";
  out << "\n";
  const std::string maker = Meta(s, "manufacturer");
  if (!maker.empty() || !Meta(s, "software").empty())
    out << "  manufacturer  " << maker << " / " << Meta(s, "software") << " "
        << Meta(s, "software_version") << "\n";
  out << "  frames        " << s.num_frames() << " (first " << s.first_frame
      << ") at " << s.frame_rate << " Hz";
  if (s.frame_rate > 0)
    out << ", " << std::setprecision(4) << s.num_frames() / s.frame_rate
        << std::setprecision(6) << " s";
  if (r.c3d && r.c3d->declared_frames != s.num_frames())
    out << " (" << r.c3d->declared_frames << " declared)";
  out << "\n  units         " << j["units"].get<std::string>()
      << " in the file (positions shown in mm)\n";
  out << "  markers       " << s.num_markers() << ", " << s.InvalidSampleCount()
      << " invalid samples\n";
  out << "  analog        " << s.analog.num_channels() << " channels";
  if (s.analog.num_channels() > 0)
    out << " at " << s.analog.rate << " Hz (" << s.analog.num_samples()
        << " samples)";
  out << "\n  events        " << s.events.size() << "\n";
  for (const MarkerEvent& e : s.events)
    out << "    " << std::setw(8) << std::fixed << std::setprecision(3)
        << e.time << std::defaultfloat << " s  " << e.label
        << (e.context.empty() ? "" : " (" + e.context + ")") << "\n";
  if (s.num_markers() > 0) {
    std::size_t width = 5;
    for (const std::string& l : s.labels) width = std::max(width, l.size());
    out << "  " << std::left << std::setw(static_cast<int>(width)) << "label"
        << std::right << "  valid frames   gaps  longest gap\n";
    for (const auto& m : j["markers"]) {
      out << "  " << std::left << std::setw(static_cast<int>(width))
          << m["label"].get<std::string>() << std::right << "  " << std::setw(6)
          << m["valid_frames"].get<int>() << "/" << std::setw(6) << std::left
          << s.num_frames() << std::right << std::setw(6)
          << m["gaps"].get<int>() << std::setw(13)
          << m["longest_gap"].get<int>() << "\n";
    }
  }
  if (!r.warnings.empty()) {
    out << "  warnings\n";
    for (const std::string& w : r.warnings) out << "    " << w << "\n";
  }
  return 0;
}

namespace {

int RunInspect(int argc, char** argv) {
  CLI::App app(
      "Describe a marker recording (C3D, TRC or CSV): format, "
      "manufacturer, frames, rates, units, markers with valid "
      "frames and gaps, analog channels, events");
  InspectOptions options;
  app.add_option("RECORDING", options.recording, ".c3d, .trc or .csv file")
      ->required();
  app.add_flag("--json", options.json, "print JSON instead of text");
  app.add_option("--rate", options.read.csv.frame_rate,
                 "frame rate of a CSV without one (Hz)");
  app.add_option("--units", options.read.csv.units,
                 "units of a CSV (mm, cm, m, in)");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  return RunInspectImpl(options, std::cout);
}

EXCLONE_REGISTER_COMMAND("inspect",
                         "describe a marker recording (C3D, TRC, CSV)",
                         RunInspect);

}  // namespace
}  // namespace exclone::cli
