#!/usr/bin/env bash
# `exclone batch --shard i/N` under a real scheduler: a one-node Slurm cluster
# (scripts/slurm-local) runs a two-task job array, task i running shard i/2 of
# a small batch (2 recordings x 3 targets, built-in data only). The union of
# the shards' outputs must be byte-identical to a local unsharded run.
# Exit 77 (CTest: skipped) with a message when Slurm cannot start here.
#
#   slurm_shard_test.sh EXCLONE_BINARY SOURCE_DIR
set -euo pipefail
exe="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
src="$(cd "$2" && pwd)"
work="$(mktemp -d -t exclone-slurm.XXXXXX)"
cluster="$work/cluster"

cleanup() {
  "$src/scripts/slurm-local" stop "$cluster" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT

# The batch: built-in heads and two built-in recordings, a few frames each
# (contact sheets are rendered where a display is, as under scripts/test).
cd "$work"
cat > job.json <<'JOB'
{"source": "builtin:human,resolution=32",
 "recordings": [
   {"name": "tour", "recording": "builtin:tour,frames=8,resolution=32"},
   {"name": "noisy",
    "recording": "builtin:tour,frames=6,resolution=32,noise=0.3,seed=3"}],
 "targets": [
   {"name": "ears",
    "mesh": "builtin:big-ears,tessellation=jittered,resolution=30,seed=7"},
   {"name": "mouth", "mesh": "builtin:wide-mouth,resolution=28"},
   {"name": "snout", "mesh": "builtin:long-snout,resolution=26"}],
 "options": {"sheet_frames": 4, "sheet_columns": 4}}
JOB

echo "== local run"
"$exe" batch job.json --out local --jobs 2 --cache local-cache --no-progress

echo "== Slurm"
rc=0
"$src/scripts/slurm-local" start "$cluster" || rc=$?
if [ "$rc" -eq 3 ]; then
  echo "SKIPPED: Slurm could not start here (see the message above)"
  exit 77
fi
[ "$rc" -eq 0 ] || exit "$rc"
# shellcheck disable=SC1091
source "$cluster/env"
cat > array.sh <<EOF
#!/usr/bin/env bash
set -euo pipefail
cd "$work"
"$exe" batch job.json --out sharded --shard "\$SLURM_ARRAY_TASK_ID/2" \\
  --cache "sharded-cache-\$SLURM_ARRAY_TASK_ID" --no-progress
EOF
chmod +x array.sh
sbatch --wait --array=0-1 --output="$work/slurm-%A_%a.out" array.sh
for f in "$work"/slurm-*.out; do echo "-- $f"; cat "$f"; done

ls sharded/report-shard-0-of-2.json sharded/report-shard-1-of-2.json >/dev/null

echo "== compare"
list() {  # every output file but the reports, relative to $1, sorted
  (cd "$1" && find . -type f ! -name 'report*' | LC_ALL=C sort)
}
if ! diff <(list local) <(list sharded); then
  echo "FAIL: the shards wrote a different set of files than the local run"
  exit 1
fi
n=0
while IFS= read -r f; do
  cmp "local/$f" "sharded/$f" || { echo "FAIL: $f differs"; exit 1; }
  n=$((n + 1))
done < <(list local)
[ "$n" -gt 0 ] || { echo "FAIL: the local run wrote no outputs"; exit 1; }
echo "PASS: $n output files byte-identical between the local run and 2 Slurm array tasks"
