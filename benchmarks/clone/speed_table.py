#!/usr/bin/env python3
"""Prints the build and apply tables of clone/README.md ("Speed") from a
clone_benchmark JSON file:
  clone_benchmark --benchmark_format=json --benchmark_out=clone.json
  python3 benchmarks/clone/speed_table.py clone.json
"""
import json
import sys


def main(path):
    bench = json.load(open(path))
    ctx = bench.get("context", {})
    print("load average at start:", ctx.get("load_avg"), " cpus:", ctx.get("num_cpus"))
    print("\n| case | target v | threads | build wall (s) | CPU all threads (s) | "
          "main-thread CPU (s) | load |")
    print("|---|---|---|---|---|---|---|")
    for b in bench["benchmarks"]:
        if not b["name"].startswith("BM_CloneBuild") or "error_occurred" in b:
            continue
        print(f"| {b['label']} | {b['target_vertices']:.0f} | {b['threads']:.0f} | "
              f"{b['wall_seconds_per_build']:.3f} | {b['cpu_seconds_per_build']:.3f} | "
              f"{b['cpu_time'] / 1000:.3f} | {b['load_average_1min']:.1f} |")
    print("\n| case | target v | best fps | mean fps | best GB/s | triad GB/s | "
          "fraction of triad | MB per frame |")
    print("|---|---|---|---|---|---|---|---|")
    for b in bench["benchmarks"]:
        if not b["name"].startswith("BM_CloneApply") or "error_occurred" in b:
            continue
        print(f"| {b['label']} | {b['target_vertices']:.0f} | "
              f"{b['best_frames_per_second']:.0f} | {b['frames_per_second']:.0f} | "
              f"{b['best_GB_per_second']:.1f} | {b['triad_GB_per_second']:.1f} | "
              f"{b['fraction_of_triad']:.2f} | {b['bytes_per_frame'] / 1e6:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "clone.json")
