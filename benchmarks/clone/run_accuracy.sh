#!/bin/sh
# Accuracy cases 1, 3, 4 of issue 3 with the exclone CLI: writes
# <work>/<case>_<config>/ (cloned OBJs, summary.json) and <...>.eval.json.
#   run_accuracy.sh BUILD_DIR SHARED_DATA WORK_DIR
set -eu
X="$1/apps/exclone"; D="$2"; W="$3"
F="$D/faces/ict_facekit"; B="$D/bench"
HERE=$(dirname "$0")
mkdir -p "$W"
python3 "$HERE/ict_landmarks.py" "$F/regions_and_landmarks.txt" "$W/src.json"
python3 "$HERE/ict_landmarks.py" "$F/regions_and_landmarks.txt" "$W/remeshed.json" \
  --positions-from "$F/identities/identity_sample.obj"
python3 "$HERE/ict_landmarks.py" "$F/regions_and_landmarks.txt" "$W/affine.json" \
  --positions-from "$B/ict_affine/identity_sample/identity_affine.obj"
run() {  # case target landmarks reference config flags...
  c=$1; t=$2; l=$3; r=$4; name=$5; shift 5
  out="$W/${c}_$name"
  "$X" clone --source "$F/neutral.obj" --source-landmarks "$W/src.json" \
    --target "$t" --target-landmarks "$l" --blendshapes "$F/expressions" \
    --out "$out" "$@" > "$out.log" 2>&1
  face=""
  [ "$c" = case1 ] && face="--face-first 0 --face-last 9408"
  "$X" evaluate --result "$out" --reference "$r" --mesh "$t" $face --json > "$out.eval.json"
}
for cfg in "naive --naive" "naive_gcv --naive --gcv" \
           "paper_pure" "paper_affine --affine" \
           "affine_nolippts --affine --no-lip-points" \
           "jacobian --affine --no-lip-points --estimator jacobian --jacobian-smoothing 100" \
           "global_affine --affine --no-lip-points --estimator global-affine" \
           "closest_noadjust --affine --no-lip-points --no-projection --closest-point --no-direction --no-magnitude" \
           "closest_global_affine --affine --no-lip-points --no-projection --closest-point --estimator global-affine" \
           "naive_gcv_s05 --naive --gcv --rbf-shape 0.5" \
           "paper_affine_s05 --affine --rbf-shape 0.5" \
           "jacobian_s05 --affine --no-lip-points --estimator jacobian --jacobian-smoothing 100 --rbf-shape 0.5" \
           "closest_global_affine_s05 --affine --no-lip-points --no-projection --closest-point --estimator global-affine --rbf-shape 0.5" \
           "global_affine_nolips_s05 --affine --no-lips --no-projection --closest-point --estimator global-affine --rbf-shape 0.5" \
           "global_affine_nolips_s05_icp --affine --no-lips --no-projection --closest-point --estimator global-affine --rbf-shape 0.5 --icp-iterations 3 --icp-samples 1000" \
           "naive_gcv_s05_icp --naive --gcv --rbf-shape 0.5 --icp-iterations 3 --icp-samples 1000"; do
  set -- $cfg; name=$1; shift
  run case1 "$F/neutral.obj" "$W/src.json" "$F/expressions" "$name" "$@"
  run case3 "$B/ict_remeshed/identity_sample/target.obj" "$W/remeshed.json" \
    "$B/ict_remeshed/identity_sample/reference" "$name" "$@"
  run case4 "$B/ict_affine/identity_sample/target.obj" "$W/affine.json" \
    "$B/ict_affine/identity_sample/reference" "$name" "$@"
done
