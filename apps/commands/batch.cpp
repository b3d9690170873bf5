// exclone batch JOB.json [--out DIR] [--jobs N] [--shard i/N] [--cache DIR]:
// many recordings × many targets (pipeline/batch.h), in parallel, resumable,
// shardable (0-based i, so `--shard $SLURM_ARRAY_TASK_ID/2` works), with a
// JSON + HTML report.
#include <cstdio>
#include <iostream>

#include <unistd.h>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/pipeline/batch.h"

namespace exclone::cli {
namespace {
namespace fs = std::filesystem;

void DrawProgress(const pipeline::BatchProgress& p) {
  constexpr int kWidth = 30;
  const int filled = p.total ? kWidth * p.done / p.total : kWidth;
  std::string bar(filled, '#');
  bar.resize(kWidth, '-');
  std::fprintf(stderr, "\rbatch [%s] %d/%d jobs (%d skipped, %d failed)  "
               "%.1f frames/s  ", bar.c_str(), p.done, p.total, p.skipped,
               p.failed, p.frames_per_second);
  if (p.eta_seconds >= 0) {
    std::fprintf(stderr, "ETA %.0f s   ", p.eta_seconds);
  } else {
    std::fprintf(stderr, "ETA ?     ");
  }
  std::fflush(stderr);
}

int RunBatchCommand(int argc, char** argv) {
  CLI::App app(
      "Run many recordings x many targets: each recording solved once, each "
      "operator built once and cached by content, jobs in parallel, "
      "resumable (finished jobs are skipped), shardable; ends with "
      "report.json + report.html (sharded: report-shard-i-of-N.json)");
  std::string job_path, out, cache, shard;
  pipeline::BatchOptions o;
  bool progress = false, no_progress = false;
  app.add_option("job", job_path, "JOB.json (format: README, pipeline/batch.h)")
      ->required();
  app.add_option("--out", out, "output folder (default: <JOB stem>-out beside JOB.json)");
  app.add_option("--jobs", o.jobs, "worker threads")->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("--shard", shard, "i/N: run the jobs k with k mod N = i (0-based)");
  app.add_option("--cache", cache, "operator cache folder (default: OUT/cache)");
  app.add_option("--max-jobs", o.max_jobs,
                 "stop after running this many jobs (the rest: a later run)");
  app.add_flag("--progress", progress, "draw the progress bar even without a terminal");
  app.add_flag("--no-progress", no_progress, "no progress bar");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  const pipeline::BatchJob job = pipeline::ReadBatchJob(job_path);
  if (!shard.empty()) pipeline::ParseShard(shard, &o.shard_index, &o.shard_count);
  const fs::path jp(job_path);
  o.out = !out.empty() ? fs::path(out)
                       : jp.parent_path() / (jp.stem().string() + "-out");
  o.cache = cache;
  const bool draw = !no_progress && (progress || ::isatty(STDERR_FILENO));
  if (draw) o.progress = DrawProgress;
  const pipeline::BatchReport r = pipeline::RunBatch(job, o);
  if (draw) std::fprintf(stderr, "\n");
  for (const auto& jr : r.jobs) {
    if (jr.status == "failed") {
      std::cerr << "failed: " << jr.recording << " -> " << jr.target << ": "
                << jr.error << "\n";
    }
  }
  if (!r.contact_sheet_note.empty()) std::cout << r.contact_sheet_note << "\n";
  std::printf("%zu jobs: %d done, %d skipped, %d failed, %d not run; "
              "operators: %d from the cache, %d built; %lld frames in %.2f s "
              "(%.1f frames/s)\nreport %s\n",
              r.jobs.size(), r.done, r.skipped, r.failed, r.not_run,
              r.cache_hits, r.cache_builds, r.frames_cloned, r.seconds,
              r.frames_per_second, r.report_json.string().c_str());
  std::fflush(stdout);
  return r.failed > 0 ? 1 : 0;
}

EXCLONE_REGISTER_COMMAND("batch",
                         "many recordings x many targets: parallel, cached, "
                         "resumable, shardable, with a report",
                         RunBatchCommand);

}  // namespace
}  // namespace exclone::cli
