// `exclone batch JOB.json`: many recordings × many targets.
//
// Each recording is solved once; each (source, target) cloning operator is
// built once and cached on disk under a hash of its inputs' content
// (stages.h: OperatorKey); the (recording, target) jobs run on a pool of
// threads; the batch is resumable (a job whose summary.json exists is
// skipped; every output is written atomically) and shardable: `--shard i/N`
// (0-based i) takes jobs k with k mod N = i, where k = r·#targets + t counts
// the jobs in the file's order. Outputs (byte-identical for any --jobs or
// --shard, since no timing or timestamp enters them):
//   OUT/<recording>/source/...          the solve (stages.h: SolveRecording)
//   OUT/<recording>/<target>/...        the clone + contact_sheet.png
// Reports (timings, cache hits; not byte-stable):
//   unsharded: OUT/report.json and OUT/report.html
//   sharded:   OUT/report-shard-<i>-of-<N>.json
// The cache defaults to OUT/cache.
//
// JOB.json (relative paths are relative to the JOB.json's folder):
//   {"source": "builtin:human",              // default source face
//    "source_landmarks": "src.json",         // optional
//    "recordings": [
//      {"name": "speech", "recording": "recordings/speech.c3d",
//       "map": "recordings/speech.marker_map.json",  // optional: else bound
//       "source": "face.obj", "source_landmarks": "..."},  // optional
//      {"recording": "builtin:tour,frames=61"}],
//    "targets": [
//      {"name": "ears", "mesh": "builtin:big-ears,tessellation=jittered",
//       "landmarks": "ears.json"}],           // optional
//    "options": {"glb": true, "contact_sheet": true, "sheet_frames": 8,
//                "sheet_columns": 4, "tile_width": 220, "view_height": 200,
//                "lambda": 0.01,              // fixed λ; absent: GCV
//                "loss": "huber", "temporal": 0.0,
//                "estimator": "paper",        // paper, jacobian, global-affine
//                "icp_iterations": 2, "lips": true}}   // the defaults
// Names default to the file stem / built-in name and must be unique and
// made of letters, digits, '.', '_' and '-'; no target may be "source".
#pragma once

#include <filesystem>
#include <optional>
#include <functional>
#include <string>
#include <vector>

#include "exclone/pipeline/stages.h"

namespace exclone::pipeline {

struct BatchRecordingSpec {
  std::string name;
  std::string recording;  ///< file or builtin:tour,...
  std::filesystem::path map;
  std::string source;     ///< face file or builtin:STYLE,...
  std::filesystem::path source_landmarks;
};

struct BatchTargetSpec {
  std::string name;
  std::string mesh;
  std::filesystem::path landmarks;
  /// The target's "part_motion": a rule for all its secondary parts
  /// ("rigid", "still", "follow") or an object {"all": rule, "1": rule, …}
  /// (parts numbered as `exclone clone` lists them). Unset: options.part_motion.
  std::optional<clone::PartMotion> part_motion;
  std::vector<std::pair<int, clone::PartMotion>> part_overrides;
};

struct BatchJob {
  std::filesystem::path path;  ///< the JOB.json (for messages)
  std::vector<BatchRecordingSpec> recordings;
  std::vector<BatchTargetSpec> targets;
  PipelineOptions options;
};

/// Parses JOB.json text; relative paths are taken relative to `path`'s
/// folder. \throws IoError "<path>: <problem>" for malformed JSON, unknown
/// keys, wrong types, missing recordings/targets, bad or duplicate names.
BatchJob ParseBatchJob(const std::string& text,
                       const std::filesystem::path& path);
/// Reads and parses JOB.json. \throws IoError naming the file.
BatchJob ReadBatchJob(const std::filesystem::path& path);

/// "i/N" with 0 <= i < N. \throws InvalidInputError naming the text.
void ParseShard(const std::string& text, int* index, int* count);

struct BatchProgress {
  int done = 0;     ///< jobs finished (including skipped and failed)
  int total = 0;    ///< jobs of this shard
  int skipped = 0;  ///< finished by an earlier run
  int failed = 0;
  long long frames = 0;  ///< frames cloned by this run
  double seconds = 0;    ///< since the start
  double frames_per_second = 0;
  double eta_seconds = -1;  ///< < 0: unknown
};

struct BatchOptions {
  std::filesystem::path out;
  std::filesystem::path cache;  ///< empty: out/cache
  int jobs = 1;                 ///< worker threads
  int shard_index = 0;
  int shard_count = 1;
  /// Stop after this many jobs have run (skipped ones do not count);
  /// the rest are reported "not run". < 0: no limit.
  int max_jobs = -1;
  /// Called (serialised) whenever a job finishes.
  std::function<void(const BatchProgress&)> progress;

  bool Check(std::string* why = nullptr) const;
};

struct BatchJobReport {
  std::string recording, target;
  /// "done", "skipped" (finished by an earlier run), "failed", "not run".
  std::string status = "not run";
  std::string error;
  /// "built", "cached" (loaded from the cache), "shared" (built earlier in
  /// this run for another recording); empty when the job did not run.
  std::string operator_from;
  std::string operator_key;
  int vertices = 0, frames = 0, landmarks = 0;
  int forward_misses = 0, reverse_misses = 0;
  int flipped_triangles_max = 0;
  double operator_build_seconds = 0;  ///< of the (possibly cached) build
  double operator_load_seconds = 0;
  double per_frame_ms = 0;
  double seconds = 0;  ///< the job's wall time in this run
  double reference_error_percent = -1;
  bool contact_sheet = false;
  std::string dir;  ///< relative to the output folder
};

struct BatchRecordingReport {
  std::string name;
  /// "solved", "loaded" (an earlier run's solve), "failed", "not needed".
  std::string status = "not needed";
  std::string error;
  int frames = 0, markers = 0;
  bool bound = false;
  double rms_residual_mm = 0;
  double bind_seconds = 0, solve_seconds = 0;
  double reference_error_percent = -1;
};

struct BatchReport {
  std::string job_file;
  int shard_index = 0, shard_count = 1, threads = 1;
  std::vector<BatchRecordingReport> recordings;
  std::vector<BatchJobReport> jobs;  ///< this shard's, in job order
  int done = 0, skipped = 0, failed = 0, not_run = 0;
  int cache_hits = 0;    ///< jobs whose operator came from the disk cache
  int cache_builds = 0;  ///< operators built by this run
  long long frames_cloned = 0;
  double seconds = 0;
  double frames_per_second = 0;
  std::string contact_sheet_note;  ///< why sheets were skipped, if they were
  std::filesystem::path report_json, report_html;
};

/// Runs the batch and writes its report. Job failures are reported, not
/// thrown. \throws InvalidInputError for bad options; IoError if the report
/// cannot be written.
BatchReport RunBatch(const BatchJob& job, const BatchOptions& options);

std::string BatchReportJson(const BatchReport& report);
/// A self-contained page: totals, per-target figures, per-job rows with the
/// contact sheets as <img> (paths relative to the output folder).
std::string BatchReportHtml(const BatchReport& report);

}  // namespace exclone::pipeline
