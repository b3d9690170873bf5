#!/bin/sh
# Issue 6 measurements (solve/README.md). Run from the repository root after
#   cmake --build build/release -j2 --target exclone exclone_solve_tests solve_benchmark
set -e
B=build/release
DATA=${EXCLONE_SHARED_DATA:-../shared/data}
OUT=${1:-/tmp/exclone_solve_accuracy}
mkdir -p "$OUT"
# 1 + 2: built-in tour and ICT take (accuracy tables print as [.. accuracy] lines).
$B/tests/solve/exclone_solve_tests --gtest_also_run_disabled_tests \
  --gtest_filter='SynthRecordingAccuracy.*:IctAccuracyTest.*' | grep 'accuracy\]\|lips\]'
# 3: Facial-Sing onto ICT, automatic binding.
C3D=$DATA/mocap/c3d/c3dorg_sample29/Facial-Sing.c3d
ICT=$DATA/faces/ict_facekit/neutral.obj
$B/apps/exclone bind --recording "$C3D" --source "$ICT" --first-vertex 0 \
  --last-vertex 9408 --out "$OUT/sing_map.json" --report "$OUT/sing_bind.json"
/usr/bin/time -f 'cpu %U s user %S s sys, wall %e s' $B/apps/exclone solve \
  --recording "$C3D" --source "$ICT" --map "$OUT/sing_map.json" --out "$OUT/sing"
# 3, without the repair (the fitted field's own inversions).
$B/apps/exclone solve --recording "$C3D" --source "$ICT" --map "$OUT/sing_map.json" \
  --flip-repair-rings 0 --out "$OUT/sing_no_repair"
# 3, other faces (session 7): whole-mesh binding.
for FACE in makehuman_hm08/head_open_mouth lee_perry_smith_head/lee_perry_smith_head; do
  NAME=$(basename $FACE)
  $B/apps/exclone bind --recording "$C3D" --source "$DATA/faces/$FACE.obj" \
    --out "$OUT/$NAME.map.json"
  $B/apps/exclone solve --recording "$C3D" --source "$DATA/faces/$FACE.obj" \
    --map "$OUT/$NAME.map.json" --out "$OUT/sing_$NAME"
done
# 5: the same with the blendshape layer (ICT's 55 shapes; solve/README.md §5).
/usr/bin/time -f 'cpu %U s user %S s sys, wall %e s' $B/apps/exclone solve \
  --recording "$C3D" --source "$ICT" --map "$OUT/sing_map.json" \
  --blendshapes "$DATA/faces/ict_facekit/expressions" --out "$OUT/sing_layer"
xvfb-run -a $B/apps/exclone render --source "$ICT" \
  --source-animation "$OUT/sing/animation.pc2" --out "$OUT/sing_render" \
  --frames 575,837,1087,1500 --sheet-frames 575,837,1087,1500 --columns 2 \
  --width 640 --height 480
# 3, session 7: the fitted field (top) over the repaired frames (bottom).
xvfb-run -a $B/apps/exclone render --source "$ICT" \
  --source-animation "$OUT/sing_no_repair/animation.pc2" --target "$ICT" \
  --target-animation "$OUT/sing/animation.pc2" --out "$OUT/sing_repair_render" \
  --frames 843,857,977 --sheet-frames 843,857,977 --columns 3 \
  --width 640 --height 480
# 4: per-frame speed (CPU time is the number to read under load).
$B/benchmarks/solve_benchmark --benchmark_format=json \
  --benchmark_out="$OUT/solve_benchmark.json"
