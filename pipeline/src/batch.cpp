// `exclone batch` (batch.h): job file, sharding, a thread pool over the
// (recording, target) jobs with lazily shared solves and operators, a
// render queue served by the calling thread (VTK is used from one thread
// only), resumable outputs and the reports.
#include "exclone/pipeline/batch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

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

// ---- job file ---------------------------------------------------------------

[[noreturn]] void Fail(const fs::path& path, const std::string& what) {
  throw IoError(path.string() + ": " + what);
}

void CheckKeys(const fs::path& path, const json& j, const std::string& where,
               const std::set<std::string>& known) {
  if (!j.is_object()) Fail(path, where + " must be an object");
  for (const auto& [k, v] : j.items()) {
    if (!known.count(k)) {
      std::string list;
      for (const auto& n : known) list += (list.empty() ? "" : ", ") + n;
      Fail(path, where + ": unknown key '" + k + "' (known: " + list + ")");
    }
  }
}

std::string GetString(const fs::path& path, const json& j, const char* key,
                      const std::string& where, const std::string& fallback = "") {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_string()) Fail(path, where + "." + key + " must be a string");
  return j[key].get<std::string>();
}

double GetNumber(const fs::path& path, const json& j, const char* key,
                 const std::string& where, double fallback) {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_number()) Fail(path, where + "." + key + " must be a number");
  return j[key].get<double>();
}

bool GetBool(const fs::path& path, const json& j, const char* key,
             const std::string& where, bool fallback) {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_boolean()) Fail(path, where + "." + key + " must be true or false");
  return j[key].get<bool>();
}

int GetInt(const fs::path& path, const json& j, const char* key,
           const std::string& where, int fallback) {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_number_integer()) Fail(path, where + "." + key + " must be an integer");
  return j[key].get<int>();
}

// A file path relative to the job file; built-in specs pass through.
std::string Resolve(const fs::path& job, const std::string& p) {
  if (p.empty() || IsBuiltinSpec(p)) return p;
  const fs::path q(p);
  return q.is_absolute() ? p : (job.parent_path() / q).lexically_normal().string();
}

void CheckName(const fs::path& path, const std::string& name,
               const std::string& where) {
  if (name.empty()) Fail(path, where + ": empty name");
  for (char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' ||
          c == '-')) {
      Fail(path, where + ": name '" + name +
                     "' may only use letters, digits, '.', '_' and '-'");
    }
  }
  if (name == "." || name == "..") Fail(path, where + ": bad name '" + name + "'");
}

// A target's "part_motion": "rule" or {"all": "rule", "1": "rule", …}.
void ParsePartRules(const fs::path& path, const json& j, const std::string& where,
                    BatchTargetSpec* s) {
  const std::string w = where + ".part_motion";
  auto rule = [&](const json& v, const std::string& at) {
    const auto m = v.is_string() ? clone::ParsePartMotion(v.get<std::string>())
                                 : std::optional<clone::PartMotion>();
    if (!m) Fail(path, at + " must be \"follow\", \"still\" or \"rigid\"");
    return *m;
  };
  if (j.is_string()) {
    s->part_motion = rule(j, w);
    return;
  }
  if (!j.is_object()) Fail(path, w + " must be a rule or an object of rules by part");
  for (const auto& [key, value] : j.items()) {
    if (key == "all") {
      s->part_motion = rule(value, w + ".all");
      continue;
    }
    int k = 0;
    try {
      std::size_t used = 0;
      k = std::stoi(key, &used);
      if (used != key.size()) k = 0;
    } catch (const std::exception&) {
      k = 0;
    }
    if (k < 1) Fail(path, w + ": key '" + key + "' is neither \"all\" nor a part number >= 1");
    s->part_overrides.emplace_back(k, rule(value, w + "." + key));
  }
}

void ParseOptions(const fs::path& path, const json& j, PipelineOptions* o) {
  const std::string w = "options";
  CheckKeys(path, j, w,
            {"glb", "contact_sheet", "sheet_frames", "sheet_columns",
             "tile_width", "view_height", "lambda", "loss", "temporal",
             "estimator", "icp_iterations", "lips", "part_motion", "flip_repair_rings"});
  o->write_glb = GetBool(path, j, "glb", w, o->write_glb);
  o->contact_sheet = GetBool(path, j, "contact_sheet", w, o->contact_sheet);
  o->sheet_frames = GetInt(path, j, "sheet_frames", w, o->sheet_frames);
  o->sheet_columns = GetInt(path, j, "sheet_columns", w, o->sheet_columns);
  o->tile_width = GetInt(path, j, "tile_width", w, o->tile_width);
  o->view_height = GetInt(path, j, "view_height", w, o->view_height);
  if (j.contains("lambda")) {
    o->solve.gcv = false;
    o->solve.fit.regularization = GetNumber(path, j, "lambda", w, 0);
  }
  const std::string loss = GetString(path, j, "loss", w, "huber");
  if (loss == "huber") o->solve.fit.loss = solve::RobustLoss::kHuber;
  else if (loss == "cauchy") o->solve.fit.loss = solve::RobustLoss::kCauchy;
  else if (loss == "none") o->solve.fit.loss = solve::RobustLoss::kNone;
  else Fail(path, "options.loss must be huber, cauchy or none");
  o->solve.fit.temporal_weight =
      GetNumber(path, j, "temporal", w, o->solve.fit.temporal_weight);
  // Absent: the clone's default (global-affine), as without an options
  // block (before session 10 an options block without it meant "paper").
  if (j.contains("estimator")) {
    const std::string est = GetString(path, j, "estimator", w, "");
    if (est == "paper") o->clone.estimator = clone::AdjustmentEstimator::kFramesAndBoxes;
    else if (est == "jacobian") o->clone.estimator = clone::AdjustmentEstimator::kMorphJacobian;
    else if (est == "global-affine") o->clone.estimator = clone::AdjustmentEstimator::kGlobalAffine;
    else Fail(path, "options.estimator must be paper, jacobian or global-affine");
  }
  if (j.contains("part_motion")) {
    const auto rule = clone::ParsePartMotion(GetString(path, j, "part_motion", w, ""));
    if (!rule) Fail(path, "options.part_motion must be follow, still or rigid");
    o->clone.part_motion = *rule;
  }
  o->clone.icp_iterations = GetInt(path, j, "icp_iterations", w, o->clone.icp_iterations);
  o->clone.use_lip_contact_line = GetBool(path, j, "lips", w, o->clone.use_lip_contact_line);
  o->target_flip_repair_rings =
      GetInt(path, j, "flip_repair_rings", w, o->target_flip_repair_rings);
  std::string why;
  if (!o->Check(&why)) Fail(path, "options: " + why);
}

// ---- lazily computed shared values -------------------------------------------

// The first caller of Get(key) computes the value; concurrent callers wait
// for it; an exception is rethrown to every caller.
template <typename T>
class Lazy {
 public:
  template <typename F>
  std::shared_ptr<const T> Get(const std::string& key, F compute,
                               bool* computed_here = nullptr) {
    std::promise<std::shared_ptr<const T>> promise;
    std::shared_future<std::shared_ptr<const T>> future;
    bool mine = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = values_.find(key);
      if (it == values_.end()) {
        future = promise.get_future().share();
        values_.emplace(key, future);
        mine = true;
      } else {
        future = it->second;
      }
    }
    if (computed_here) *computed_here = mine;
    if (mine) {
      try {
        promise.set_value(std::make_shared<const T>(compute()));
      } catch (...) {
        promise.set_exception(std::current_exception());
      }
    }
    return future.get();
  }

 private:
  std::mutex mutex_;
  std::map<std::string, std::shared_future<std::shared_ptr<const T>>> values_;
};

struct SolvedInput {
  RecordingInput recording;
  SolvedRecording solved;
};

// A cloned job waiting for its contact sheet (rendered by the calling
// thread) before its summary.json marks it finished.
struct SheetRequest {
  std::size_t job;
  std::shared_ptr<const FaceInput> source, target;
  std::shared_ptr<const SolvedInput> solved;
  std::shared_ptr<TargetResult> result;
  std::string summary;
  fs::path dir;
  std::string title;
};

void FillFromSummary(const json& s, BatchJobReport* r) {
  r->vertices = s.value("vertices", 0);
  r->frames = s.value("frames", 0);
  r->operator_key = s.value("operator_key", "");
  r->flipped_triangles_max = s.value("flipped_triangles_max", 0);
  if (s.contains("reference_error_percent") &&
      s["reference_error_percent"].is_number()) {
    r->reference_error_percent = s["reference_error_percent"].get<double>();
  }
  if (s.contains("clone")) {
    const json& c = s["clone"];
    r->landmarks = c.value("landmarks", 0);
    if (c.contains("projection")) {
      r->forward_misses = c["projection"].value("forward_misses", 0);
      r->reverse_misses = c["projection"].value("reverse_misses", 0);
    }
  }
}

json Optional(double v) { return v >= 0 ? json(v) : json(nullptr); }

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Fixed(double v, int digits = 2) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(digits);
  os << v;
  return os.str();
}

}  // namespace

BatchJob ParseBatchJob(const std::string& text, const fs::path& path) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    Fail(path, std::string("malformed JSON: ") + e.what());
  }
  CheckKeys(path, j, "job", {"source", "source_landmarks", "recordings", "targets", "options"});
  BatchJob job;
  job.path = path;
  const std::string source =
      Resolve(path, GetString(path, j, "source", "job", "builtin:human"));
  const std::string source_lm =
      Resolve(path, GetString(path, j, "source_landmarks", "job"));
  if (!j.contains("recordings") || !j["recordings"].is_array() ||
      j["recordings"].empty()) {
    Fail(path, "\"recordings\" must be a non-empty array");
  }
  if (!j.contains("targets") || !j["targets"].is_array() || j["targets"].empty()) {
    Fail(path, "\"targets\" must be a non-empty array");
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < j["recordings"].size(); ++i) {
    const json& r = j["recordings"][i];
    const std::string w = "recordings[" + std::to_string(i) + "]";
    CheckKeys(path, r, w, {"name", "recording", "map", "source", "source_landmarks"});
    BatchRecordingSpec s;
    s.recording = Resolve(path, GetString(path, r, "recording", w));
    if (s.recording.empty()) Fail(path, w + ": \"recording\" is required");
    s.name = GetString(path, r, "name", w, RecordingName(s.recording));
    CheckName(path, s.name, w);
    if (!names.insert(s.name).second) {
      Fail(path, w + ": recording name '" + s.name + "' is used twice");
    }
    s.map = Resolve(path, GetString(path, r, "map", w));
    s.source = Resolve(path, GetString(path, r, "source", w, source));
    s.source_landmarks = Resolve(path, GetString(path, r, "source_landmarks", w, source_lm));
    job.recordings.push_back(s);
  }
  names.clear();
  for (std::size_t i = 0; i < j["targets"].size(); ++i) {
    const json& t = j["targets"][i];
    const std::string w = "targets[" + std::to_string(i) + "]";
    CheckKeys(path, t, w, {"name", "mesh", "landmarks", "part_motion"});
    BatchTargetSpec s;
    s.mesh = Resolve(path, GetString(path, t, "mesh", w));
    if (s.mesh.empty()) Fail(path, w + ": \"mesh\" is required");
    try {
      s.name = GetString(path, t, "name", w, FaceName(s.mesh));
    } catch (const InvalidInputError& e) {
      Fail(path, w + ": " + e.what());
    }
    CheckName(path, s.name, w);
    if (s.name == "source") Fail(path, w + ": a target may not be named 'source'");
    if (!names.insert(s.name).second) {
      Fail(path, w + ": target name '" + s.name + "' is used twice");
    }
    s.landmarks = Resolve(path, GetString(path, t, "landmarks", w));
    if (t.contains("part_motion")) ParsePartRules(path, t["part_motion"], w, &s);
    job.targets.push_back(s);
  }
  if (j.contains("options")) ParseOptions(path, j["options"], &job.options);
  return job;
}

BatchJob ReadBatchJob(const fs::path& path) {
  return ParseBatchJob(ReadFileToString(path), path);
}

void ParseShard(const std::string& text, int* index, int* count) {
  const auto slash = text.find('/');
  try {
    if (slash != std::string::npos) {
      std::size_t a = 0, b = 0;
      const int i = std::stoi(text.substr(0, slash), &a);
      const int n = std::stoi(text.substr(slash + 1), &b);
      if (a == slash && b == text.size() - slash - 1 && n >= 1 && i >= 0 && i < n) {
        *index = i;
        *count = n;
        return;
      }
    }
  } catch (const std::exception&) {
  }
  throw InvalidInputError("--shard '" + text +
                          "': expected i/N with 0 <= i < N (0-based, e.g. 0/2)");
}

bool BatchOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (out.empty()) return fail("an output folder is required");
  if (jobs < 1) return fail("--jobs must be >= 1");
  if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count) {
    return fail("--shard i/N needs 0 <= i < N");
  }
  return true;
}

BatchReport RunBatch(const BatchJob& job, const BatchOptions& o) {
  std::string why;
  if (!o.Check(&why)) throw InvalidInputError("batch: " + why);
  const auto start = Clock::now();
  const fs::path cache = o.cache.empty() ? o.out / "cache" : o.cache;
  fs::create_directories(o.out);

  BatchReport report;
  report.job_file = job.path.string();
  report.shard_index = o.shard_index;
  report.shard_count = o.shard_count;
  report.threads = o.jobs;
  const std::size_t nt = job.targets.size();
  for (const auto& r : job.recordings) {
    BatchRecordingReport rr;
    rr.name = r.name;
    report.recordings.push_back(rr);
  }
  struct JobRef {
    std::size_t recording, target;
  };
  std::vector<JobRef> refs;
  for (std::size_t r = 0; r < job.recordings.size(); ++r) {
    for (std::size_t t = 0; t < nt; ++t) {
      const std::size_t k = r * nt + t;
      if (static_cast<int>(k % o.shard_count) != o.shard_index) continue;
      refs.push_back({r, t});
      BatchJobReport jr;
      jr.recording = job.recordings[r].name;
      jr.target = job.targets[t].name;
      jr.dir = jr.recording + "/" + jr.target;
      report.jobs.push_back(jr);
    }
  }

  // Parallel jobs already use the cores: each operator build runs on one
  // thread then (the operator does not depend on the thread count).
  PipelineOptions options = job.options;
  if (o.jobs > 1) options.clone.num_threads = 1;

  std::string no_sheet;
  const bool sheets = job.options.contact_sheet && ContactSheetAvailable(&no_sheet);
  if (!job.options.contact_sheet) no_sheet = "contact sheets not requested";
  report.contact_sheet_note = sheets ? "" : no_sheet;

  std::mutex mutex;  // guards report, progress, queue
  std::condition_variable cv;
  std::deque<SheetRequest> queue;
  BatchProgress progress;
  progress.total = static_cast<int>(refs.size());
  int ran = 0;
  double run_seconds = 0;
  auto finish = [&](std::size_t k, const std::string& status) {
    // Called with `mutex` held.
    BatchJobReport& jr = report.jobs[k];
    jr.status = status;
    ++progress.done;
    if (status == "skipped") ++progress.skipped;
    if (status == "failed") ++progress.failed;
    if (status == "done") {
      progress.frames += jr.frames;
      ++ran;
      run_seconds += jr.seconds;
    }
    progress.seconds = Since(start);
    progress.frames_per_second =
        progress.seconds > 0 ? progress.frames / progress.seconds : 0;
    const int left = progress.total - progress.done;
    // Wall time per job so far, which already reflects the thread count.
    progress.eta_seconds =
        left == 0 ? 0 : ran > 0 ? progress.seconds / ran * left : -1;
    if (o.progress) o.progress(progress);
  };

  Lazy<FaceInput> faces;
  Lazy<SolvedInput> solves;
  Lazy<OperatorEntry> operators;
  std::atomic<std::size_t> next{0};
  std::atomic<int> started{0};
  std::atomic<int> workers_left{o.jobs};

  auto face = [&](const std::string& spec, const fs::path& landmarks,
                  const std::string& name) {
    return faces.Get(spec + "\n" + landmarks.string() + "\n" + name,
                     [&] { return LoadFace(spec, name, landmarks); });
  };

  auto run_job = [&](std::size_t k) {
    const JobRef ref = refs[k];
    const BatchRecordingSpec& rs = job.recordings[ref.recording];
    const BatchTargetSpec& ts = job.targets[ref.target];
    const fs::path dir = o.out / rs.name / ts.name;
    const auto t0 = Clock::now();
    auto source = face(rs.source, rs.source_landmarks, "source");
    auto solved = solves.Get(rs.name, [&] {
      SolvedInput s;
      s.recording = LoadRecording(rs.recording, rs.map, rs.name);
      const fs::path sdir = o.out / rs.name / "source";
      auto loaded = LoadSolvedRecording(sdir, *source, s.recording.sequence.frame_rate);
      if (loaded) {
        s.solved = std::move(*loaded);
      } else {
        // Single-threaded per recording (the fit is), so the bytes do not
        // depend on --jobs.
        s.solved = SolveRecording(s.recording, *source, options, sdir);
      }
      std::lock_guard<std::mutex> lock(mutex);
      BatchRecordingReport& rr = report.recordings[ref.recording];
      rr.status = s.solved.loaded ? "loaded" : "solved";
      rr.frames = s.solved.animation.num_frames();
      rr.markers = s.solved.num_markers;
      rr.bound = s.solved.bound;
      rr.rms_residual_mm = s.solved.rms_residual_mm;
      rr.bind_seconds = s.solved.bind_seconds;
      rr.solve_seconds = s.solved.solve_seconds;
      rr.reference_error_percent = s.solved.reference_error_percent;
      return s;
    });
    auto target = face(ts.mesh, ts.landmarks, ts.name);
    clone::CloneOptions clone_options = options.clone;
    if (ts.part_motion) clone_options.part_motion = *ts.part_motion;
    clone_options.part_motion_overrides = ts.part_overrides;
    const std::string key = OperatorKey(*source, *target, clone_options);
    bool here = false;
    auto op = operators.Get(key, [&] {
      return BuildOrLoadOperator(*source, *target, clone_options, cache);
    }, &here);
    auto result = std::make_shared<TargetResult>(CloneToTarget(
        *op, *target, solved->solved, solved->recording, options, dir));
    std::string summary = TargetSummaryJson(*op, *result);
    {
      std::lock_guard<std::mutex> lock(mutex);
      BatchJobReport& jr = report.jobs[k];
      jr.operator_from = !here ? "shared" : op->from_cache ? "cached" : "built";
      jr.operator_key = op->key;
      jr.vertices = result->num_vertices;
      jr.frames = result->num_frames;
      jr.landmarks = op->figures.num_landmarks;
      jr.forward_misses = op->figures.forward_misses;
      jr.reverse_misses = op->figures.reverse_misses;
      jr.flipped_triangles_max = result->flipped_triangles_max;
      jr.operator_build_seconds = op->build_seconds;
      jr.operator_load_seconds = op->load_seconds;
      jr.per_frame_ms =
          result->num_frames ? 1000.0 * result->apply_seconds / result->num_frames : 0;
      jr.reference_error_percent = result->reference_error_percent;
      jr.seconds = Since(t0);
      if (here && op->from_cache) ++report.cache_hits;
      if (here && !op->from_cache) ++report.cache_builds;
    }
    if (!sheets) {
      WriteSummary(dir, summary);
      std::lock_guard<std::mutex> lock(mutex);
      finish(k, "done");
      return;
    }
    std::lock_guard<std::mutex> lock(mutex);
    queue.push_back({k, source, target, solved, result, std::move(summary), dir,
                     rs.name + " cloned onto " + ts.name});
    cv.notify_all();
  };

  auto worker = [&] {
    for (;;) {
      const std::size_t k = next++;
      if (k >= refs.size()) break;
      const fs::path dir = o.out / report.jobs[k].dir;
      std::error_code ec;
      if (fs::exists(dir / "summary.json", ec)) {
        // Finished by an earlier run: only read its figures back.
        std::lock_guard<std::mutex> lock(mutex);
        try {
          FillFromSummary(json::parse(ReadFileToString(dir / "summary.json")),
                          &report.jobs[k]);
          report.jobs[k].contact_sheet = fs::exists(dir / "contact_sheet.png", ec);
        } catch (const std::exception&) {
        }
        finish(k, "skipped");
        continue;
      }
      if (o.max_jobs >= 0 && started++ >= o.max_jobs) {
        std::lock_guard<std::mutex> lock(mutex);
        ++progress.done;  // counted, not run
        continue;
      }
      try {
        run_job(k);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mutex);
        report.jobs[k].error = e.what();
        finish(k, "failed");
      }
    }
    std::lock_guard<std::mutex> lock(mutex);
    --workers_left;
    cv.notify_all();
  };

  std::vector<std::thread> pool;
  for (int i = 0; i < o.jobs; ++i) pool.emplace_back(worker);
  // The calling thread renders the contact sheets as jobs hand them over.
  for (;;) {
    std::unique_lock<std::mutex> lock(mutex);
    cv.wait(lock, [&] { return !queue.empty() || workers_left == 0; });
    if (queue.empty()) break;
    SheetRequest req = std::move(queue.front());
    queue.pop_front();
    lock.unlock();
    std::string error;
    bool drawn = false;
    const auto t0 = Clock::now();
    try {
      SheetLayout layout;
      layout.frames = ChooseSheetFrames(req.solved->solved.animation,
                                        req.source->mesh.positions,
                                        job.options.sheet_frames);
      layout.columns = job.options.sheet_columns;
      layout.tile_width = job.options.tile_width;
      layout.view_height = job.options.view_height;
      layout.title = req.title;
      WriteContactSheet(req.dir / "contact_sheet.png",
                        {{"source", &req.source->mesh, &req.solved->solved.animation},
                         {req.target->name, &req.target->mesh, &req.result->animation}},
                        layout);
      drawn = true;
      WriteSummary(req.dir, req.summary);
    } catch (const std::exception& e) {
      error = e.what();
    }
    lock.lock();
    BatchJobReport& jr = report.jobs[req.job];
    jr.seconds += Since(t0);
    jr.contact_sheet = drawn;
    if (error.empty()) {
      finish(req.job, "done");
    } else {
      jr.error = error;
      finish(req.job, "failed");
    }
  }
  for (std::thread& t : pool) t.join();

  for (const BatchJobReport& jr : report.jobs) {
    if (jr.status == "done") ++report.done;
    else if (jr.status == "skipped") ++report.skipped;
    else if (jr.status == "failed") ++report.failed;
    else ++report.not_run;
  }
  report.frames_cloned = progress.frames;
  report.seconds = Since(start);
  report.frames_per_second =
      report.seconds > 0 ? report.frames_cloned / report.seconds : 0;
  if (o.shard_count > 1) {
    report.report_json = o.out / ("report-shard-" + std::to_string(o.shard_index) +
                                  "-of-" + std::to_string(o.shard_count) + ".json");
  } else {
    report.report_json = o.out / "report.json";
    report.report_html = o.out / "report.html";
  }
  const std::string text = BatchReportJson(report);
  WriteFileAtomically(report.report_json, [&](std::ostream& os) { os << text; }, false);
  if (!report.report_html.empty()) {
    const std::string html = BatchReportHtml(report);
    WriteFileAtomically(report.report_html, [&](std::ostream& os) { os << html; }, false);
  }
  return report;
}

std::string BatchReportJson(const BatchReport& r) {
  json j;
  j["job_file"] = r.job_file;
  j["shard"] = {{"index", r.shard_index}, {"count", r.shard_count}};
  j["threads"] = r.threads;
  j["jobs_total"] = r.jobs.size();
  j["done"] = r.done;
  j["skipped"] = r.skipped;
  j["failed"] = r.failed;
  j["not_run"] = r.not_run;
  j["cache_hits"] = r.cache_hits;
  j["cache_builds"] = r.cache_builds;
  j["frames_cloned"] = r.frames_cloned;
  j["seconds"] = r.seconds;
  j["frames_per_second"] = r.frames_per_second;
  j["contact_sheet_note"] = r.contact_sheet_note;
  j["recordings"] = json::array();
  for (const auto& rr : r.recordings) {
    j["recordings"].push_back({{"name", rr.name},
                               {"status", rr.status},
                               {"error", rr.error},
                               {"frames", rr.frames},
                               {"markers", rr.markers},
                               {"bound_automatically", rr.bound},
                               {"rms_residual_mm", rr.rms_residual_mm},
                               {"bind_seconds", rr.bind_seconds},
                               {"solve_seconds", rr.solve_seconds},
                               {"reference_error_percent",
                                Optional(rr.reference_error_percent)}});
  }
  j["jobs"] = json::array();
  for (const auto& jr : r.jobs) {
    j["jobs"].push_back({{"recording", jr.recording},
                         {"target", jr.target},
                         {"status", jr.status},
                         {"error", jr.error},
                         {"dir", jr.dir},
                         {"operator", jr.operator_from},
                         {"operator_key", jr.operator_key},
                         {"vertices", jr.vertices},
                         {"frames", jr.frames},
                         {"landmarks", jr.landmarks},
                         {"projection_misses", {{"forward", jr.forward_misses},
                                                {"reverse", jr.reverse_misses}}},
                         {"flipped_triangles_max", jr.flipped_triangles_max},
                         {"operator_build_seconds", jr.operator_build_seconds},
                         {"operator_load_seconds", jr.operator_load_seconds},
                         {"per_frame_ms", jr.per_frame_ms},
                         {"seconds", jr.seconds},
                         {"reference_error_percent",
                          Optional(jr.reference_error_percent)},
                         {"contact_sheet", jr.contact_sheet}});
  }
  return j.dump(1) + "\n";
}

std::string BatchReportHtml(const BatchReport& r) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">"
       "<title>exclone batch report</title><style>"
       "body{font-family:sans-serif;margin:2em;background:#fafafa}"
       "table{border-collapse:collapse;margin:1em 0}"
       "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}"
       "th{background:#eee}td.l{text-align:left}"
       ".failed{color:#b00}img{max-width:100%;border:1px solid #ccc}"
       "</style></head><body>\n";
  h << "<h1>exclone batch report</h1>\n<p>" << HtmlEscape(r.job_file) << ": "
    << r.jobs.size() << " jobs, " << r.done << " done, " << r.skipped
    << " skipped (finished earlier), " << r.failed << " failed, " << r.not_run
    << " not run; " << r.cache_hits << " operator(s) from the cache, "
    << r.cache_builds << " built; " << r.frames_cloned << " frames cloned in "
    << Fixed(r.seconds) << " s (" << Fixed(r.frames_per_second, 1)
    << " frames/s) on " << r.threads << " thread(s).</p>\n";
  if (!r.contact_sheet_note.empty()) {
    h << "<p>" << HtmlEscape(r.contact_sheet_note) << "</p>\n";
  }
  h << "<h2>Recordings</h2>\n<table><tr><th>recording</th><th>status</th>"
       "<th>frames</th><th>markers</th><th>marker RMS (mm)</th>"
       "<th>bind (s)</th><th>solve (s)</th><th>source error (%)</th></tr>\n";
  for (const auto& rr : r.recordings) {
    h << "<tr><td class=l>" << HtmlEscape(rr.name) << "</td><td class=l>"
      << HtmlEscape(rr.status) << "</td><td>" << rr.frames << "</td><td>"
      << rr.markers << "</td><td>" << Fixed(rr.rms_residual_mm, 3) << "</td><td>"
      << Fixed(rr.bind_seconds) << "</td><td>" << Fixed(rr.solve_seconds)
      << "</td><td>"
      << (rr.reference_error_percent >= 0 ? Fixed(rr.reference_error_percent) : "–")
      << "</td></tr>\n";
  }
  h << "</table>\n<h2>Targets</h2>\n<table><tr><th>target</th><th>vertices</th>"
       "<th>landmarks</th><th>projection misses (fwd/rev)</th>"
       "<th>operator build (s)</th><th>per frame (ms)</th>"
       "<th>mean error (%)</th></tr>\n";
  std::vector<std::string> order;
  for (const auto& jr : r.jobs) {
    if (std::find(order.begin(), order.end(), jr.target) == order.end()) {
      order.push_back(jr.target);
    }
  }
  for (const std::string& t : order) {
    const BatchJobReport* first = nullptr;
    double ms = 0, err = 0;
    int n_ms = 0, n_err = 0;
    for (const auto& jr : r.jobs) {
      if (jr.target != t || (jr.status != "done" && jr.status != "skipped")) continue;
      if (!first) first = &jr;
      if (jr.status == "done") {
        ms += jr.per_frame_ms;
        ++n_ms;
      }
      if (jr.reference_error_percent >= 0) {
        err += jr.reference_error_percent;
        ++n_err;
      }
    }
    if (!first) continue;
    double build = 0;
    for (const auto& jr : r.jobs) {
      if (jr.target == t) build = std::max(build, jr.operator_build_seconds);
    }
    h << "<tr><td class=l>" << HtmlEscape(t) << "</td><td>" << first->vertices
      << "</td><td>" << first->landmarks << "</td><td>" << first->forward_misses
      << " / " << first->reverse_misses << "</td><td>"
      << (build > 0 ? Fixed(build) : "–") << "</td><td>"
      << (n_ms ? Fixed(ms / n_ms, 3) : "–") << "</td><td>"
      << (n_err ? Fixed(err / n_err) : "–") << "</td></tr>\n";
  }
  h << "</table>\n<h2>Jobs</h2>\n";
  for (const auto& jr : r.jobs) {
    h << "<h3>" << HtmlEscape(jr.recording) << " → " << HtmlEscape(jr.target)
      << "</h3>\n<p" << (jr.status == "failed" ? " class=failed" : "") << ">"
      << HtmlEscape(jr.status);
    if (!jr.error.empty()) h << ": " << HtmlEscape(jr.error);
    if (!jr.operator_from.empty()) h << "; operator " << HtmlEscape(jr.operator_from);
    if (jr.frames > 0) {
      h << "; " << jr.frames << " frames, " << jr.vertices << " vertices, "
        << jr.landmarks << " landmarks, misses " << jr.forward_misses << "/"
        << jr.reverse_misses;
      if (jr.status == "done") h << ", " << Fixed(jr.per_frame_ms, 3) << " ms/frame";
      if (jr.reference_error_percent >= 0) {
        h << ", error " << Fixed(jr.reference_error_percent) << " %";
      }
    }
    h << "</p>\n";
    if (jr.contact_sheet) {
      h << "<img src=\"" << HtmlEscape(jr.dir) << "/contact_sheet.png\" alt=\""
        << HtmlEscape(jr.recording + " on " + jr.target) << "\">\n";
    }
  }
  h << "</body></html>\n";
  return h.str();
}

}  // namespace exclone::pipeline
