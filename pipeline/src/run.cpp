// `exclone run` / `exclone demo` (run.h): the stages in order, timed.
#include "exclone/pipeline/run.h"

#include <chrono>
#include <iomanip>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/pipeline/contact_sheet.h"
#include "clock.h"

namespace exclone::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

using internal::Clock;
using internal::Since;

bool Report(const ProgressCallback& cb, const std::string& stage,
            std::size_t done, std::size_t total) {
  return !cb || cb({stage, done, total});
}

}  // namespace

bool RunOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (recording.empty()) return fail("--recording is required");
  if (source.empty()) return fail("--source is required");
  if (targets.empty()) return fail("give at least one --target");
  if (out.empty()) return fail("--out is required");
  for (const RunTarget& t : targets) {
    if (t.spec.empty()) return fail("empty --target");
    if (source_landmarks.empty() != t.landmarks.empty()) {
      return fail("give --source-landmarks and one --target-landmarks per "
                  "target, or neither (automatic landmarks)");
    }
  }
  std::string w;
  if (!pipeline.Check(&w)) return fail(w);
  return true;
}

RunSummary RunPipeline(const RunOptions& o) {
  std::string why;
  if (!o.Check(&why)) throw InvalidInputError("run: " + why);
  const auto start = Clock::now();
  RunSummary s;
  auto stage = [&](const std::string& name, Clock::time_point t0) {
    s.stages.push_back({name, Since(t0)});
  };

  auto t = Clock::now();
  const RecordingInput rec = LoadRecording(o.recording, o.map);
  const FaceInput source = LoadFace(o.source, "source", o.source_landmarks);
  std::vector<FaceInput> targets;
  std::set<std::string> names = {"source"};
  for (const RunTarget& rt : o.targets) {
    FaceInput f = LoadFace(rt.spec, rt.name, rt.landmarks);
    // Two targets of the same style get distinct folders.
    std::string base = f.name;
    for (int k = 2; names.count(f.name); ++k) f.name = base + "-" + std::to_string(k);
    names.insert(f.name);
    targets.push_back(std::move(f));
  }
  stage("load inputs", t);
  s.recording = rec.name;
  s.frame_rate = rec.sequence.frame_rate;
  s.source_vertices = source.mesh.num_vertices();
  s.warnings = rec.warnings;

  t = Clock::now();
  const SolvedRecording solved = SolveRecording(
      rec, source, o.pipeline, o.out / "source",
      [&](const Progress& p) { return Report(o.progress, "solve", p.done, p.total); });
  s.stages.push_back({solved.bound ? "bind" : "read map", solved.bind_seconds});
  s.stages.push_back({"solve", solved.solve_seconds});
  (void)t;
  s.frames = solved.animation.num_frames();
  s.markers = solved.num_markers;
  s.bound = solved.bound;
  s.rms_residual_mm = solved.rms_residual_mm;
  s.source_error_percent = solved.reference_error_percent;
  s.warnings.insert(s.warnings.end(), solved.warnings.begin(),
                    solved.warnings.end());

  std::vector<TargetResult> results;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const FaceInput& target = targets[i];
    Report(o.progress, "clone " + target.name, i, targets.size());
    t = Clock::now();
    const OperatorEntry op =
        BuildOrLoadOperator(source, target, o.pipeline.clone, o.cache);
    stage("operator " + target.name + (op.from_cache ? " (cached)" : ""), t);
    t = Clock::now();
    TargetResult r = CloneToTarget(op, target, solved, rec, o.pipeline,
                                   o.out / target.name);
    WriteSummary(o.out / target.name, TargetSummaryJson(op, r));
    stage("clone + write " + target.name, t);
    RunTargetSummary ts;
    ts.name = target.name;
    ts.vertices = r.num_vertices;
    ts.landmarks = op.figures.num_landmarks;
    ts.forward_misses = op.figures.forward_misses;
    ts.reverse_misses = op.figures.reverse_misses;
    ts.operator_cached = op.from_cache;
    ts.build_seconds = op.from_cache ? 0.0 : op.build_seconds;
    ts.per_frame_ms =
        r.num_frames ? 1000.0 * r.apply_seconds / r.num_frames : 0.0;
    ts.reference_error_percent = r.reference_error_percent;
    ts.flipped_triangles_max = r.flipped_triangles_max;
    ts.glb = r.glb_written;
    s.targets.push_back(ts);
    results.push_back(std::move(r));
  }
  Report(o.progress, "clone", targets.size(), targets.size());

  if (o.pipeline.contact_sheet) {
    std::string no;
    if (ContactSheetAvailable(&no)) {
      t = Clock::now();
      std::vector<SheetView> views;
      views.push_back({"source", &source.mesh, &solved.animation});
      for (std::size_t i = 0; i < targets.size(); ++i) {
        views.push_back({targets[i].name, &targets[i].mesh, &results[i].animation});
      }
      SheetLayout layout;
      layout.frames = ChooseSheetFrames(solved.animation, source.mesh.positions,
                                        o.pipeline.sheet_frames);
      layout.columns = o.pipeline.sheet_columns;
      layout.tile_width = o.pipeline.tile_width;
      layout.view_height = o.pipeline.view_height;
      layout.title = !o.title.empty()
                         ? o.title
                         : "exclone: " + rec.name + " cloned onto " +
                               std::to_string(targets.size()) + " target(s)";
      Report(o.progress, "contact sheet", 0, 1);
      WriteContactSheet(o.out / "contact_sheet.png", views, layout);
      Report(o.progress, "contact sheet", 1, 1);
      stage("contact sheet", t);
      s.contact_sheet = true;
    } else {
      s.contact_sheet_note = "contact sheet skipped: " + no;
    }
  } else {
    s.contact_sheet_note = "contact sheet not requested";
  }
  s.total_seconds = Since(start);
  const std::string report = RunReportJson(s);
  WriteFileAtomically(o.out / "report.json",
                      [&](std::ostream& os) { os << report; }, false);
  return s;
}

std::string RunReportJson(const RunSummary& s) {
  json j;
  j["recording"] = s.recording;
  j["frames"] = s.frames;
  j["frame_rate"] = s.frame_rate;
  j["markers"] = s.markers;
  j["bound_automatically"] = s.bound;
  j["rms_residual_mm"] = s.rms_residual_mm;
  j["source_vertices"] = s.source_vertices;
  j["source_reference_error_percent"] =
      s.source_error_percent >= 0 ? json(s.source_error_percent) : json(nullptr);
  for (const RunTargetSummary& t : s.targets) {
    j["targets"].push_back(
        {{"name", t.name},
         {"vertices", t.vertices},
         {"landmarks", t.landmarks},
         {"projection_misses", {{"forward", t.forward_misses},
                                {"reverse", t.reverse_misses}}},
         {"operator_cached", t.operator_cached},
         {"operator_build_seconds", t.build_seconds},
         {"per_frame_ms", t.per_frame_ms},
         {"reference_error_percent", t.reference_error_percent >= 0
                                         ? json(t.reference_error_percent)
                                         : json(nullptr)},
         {"flipped_triangles_max", t.flipped_triangles_max},
         {"glb", t.glb}});
  }
  for (const StageTime& st : s.stages) {
    j["stages"].push_back({{"stage", st.stage}, {"seconds", st.seconds}});
  }
  j["contact_sheet"] = s.contact_sheet;
  j["contact_sheet_note"] = s.contact_sheet_note;
  j["warnings"] = s.warnings;
  j["total_seconds"] = s.total_seconds;
  return j.dump(1) + "\n";
}

std::string RunSummary::BriefReport() const {
  std::ostringstream os;
  os << std::fixed << std::setprecision(2);
  os << recording << ": " << frames << " frames at " << frame_rate << " Hz, "
     << markers << " face markers"
     << (bound ? " (bound automatically)" : " (marker map given)")
     << ", marker RMS " << rms_residual_mm << " mm";
  if (source_error_percent >= 0) {
    os << ", source error " << source_error_percent << " % (eq. 20)";
  }
  os << "\n";
  for (const RunTargetSummary& t : targets) {
    os << "  " << std::left << std::setw(24) << t.name << std::right
       << std::setw(6) << t.vertices << " vertices, " << t.landmarks
       << " landmarks, misses " << t.forward_misses << "/" << t.reverse_misses
       << ", operator "
       << (t.operator_cached ? std::string("cached")
                             : "built in " + std::to_string(t.build_seconds).substr(0, 5) + " s")
       << ", " << std::setprecision(3) << t.per_frame_ms << " ms/frame";
    if (t.reference_error_percent >= 0) {
      os << std::setprecision(2) << ", error " << t.reference_error_percent << " %";
    }
    os << "\n" << std::setprecision(2);
  }
  os << "stages:\n";
  for (const StageTime& st : stages) {
    os << "  " << std::left << std::setw(34) << st.stage << std::right
       << std::setw(8) << st.seconds << " s\n";
  }
  if (!contact_sheet) os << contact_sheet_note << "\n";
  os << "total " << total_seconds << " s\n";
  return os.str();
}

RunOptions DemoRunOptions(const fs::path& root, const fs::path& out) {
  RunOptions o;
  const fs::path rec = root / "recordings" / "speech.c3d";
  const fs::path map = root / "recordings" / "speech.marker_map.json";
  std::error_code ec;
  if (fs::exists(rec, ec) && fs::exists(map, ec)) {
    o.recording = rec.string();
    o.map = map;
  } else {
    // Not in a checkout: the same kind of session, generated.
    o.recording = "builtin:tour,noise=0.3,dropout=0.01,seed=3";
  }
  o.source = "builtin:human";
  o.targets = {{"builtin:big-ears,tessellation=jittered,seed=7", {}, "big-ears"},
               {"builtin:wide-mouth,resolution=80", {}, "wide-mouth"},
               {"builtin:long-snout,tessellation=jittered,resolution=72,seed=11",
                {}, "long-snout"}};
  o.out = out;
  o.title = "exclone demo: speech.c3d on the human head, cloned to 3 targets";
  return o;
}

}  // namespace exclone::pipeline
