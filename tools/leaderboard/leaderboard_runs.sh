#!/usr/bin/env bash
# Re-create the computed runs in leaderboard/runs/ from the real prediction files in
# $MVBENCH_DATA/predictions (default: the test data tests/data; see its SOURCES.md): score each
# with `mvbench eval --json` (strict and matlab modes; Wildtrack with and without the MvCHM border
# mask), then `mvbench leaderboard add` it. The runs record paths under $MVBENCH_DATA as
# `$MVBENCH_DATA/...` and the dataset as `--dataset NAME`, and cite each released file as
# repository@commit:path. Run from the repository root:  tools/leaderboard/leaderboard_runs.sh [--force]
set -euo pipefail
cd "$(dirname "$0")/../.."
FORCE=${1:-}
export MVBENCH_DATA=${MVBENCH_DATA:-tests/data}
P=$MVBENCH_DATA/predictions
WT="--dataset wildtrack"
MASK="--mask $MVBENCH_DATA/wildtrack/masks/n_mask.npy --mask-grid mvchm-wildtrack --mask-mode pred-only"
OUT=${TMPDIR:-/tmp}/mvbench-leaderboard-runs
rm -rf "$OUT"; mkdir -p "$OUT"
trap 'rm -rf "$OUT"' EXIT

# name|label|citation|note|inputs|eval arguments
RUNS=(
"mvdet-demo|MVDet (released test-demo.txt)|Y. Hou, L. Zheng, S. Gould. Multiview Detection with Feature Perspective Transformation. ECCV 2020. arXiv:2007.07247.|hou-yz/MVDet@18638e3695022c61fa5e98bc774f36950f19bba0:multiview_detector/evaluation/test-demo.txt; the MVDet paper reports 88.2 MODA unmasked|images|$P/mvdet_wildtrack/test-demo.txt --format mvdet $WT"
"mvchm-all-res|MvCHM (released all_res.txt)|J. Ma, Z. Duan, L. Zheng, C. Nguyen. Multiview Detection with Cardboard Human Modeling. ACCV 2024. arXiv:2207.02013.|Jiahao-Ma/MvCHM@adfc74ddea0f0d1f6c4ad79e82328e08cde3d6ba:lib/evaluation/pyeval/all_res.txt; also committed in mvRPN-det in 2021, so possibly not the paper's final output|images|$P/mvchm_wildtrack/all_res.txt --format mvchm $WT"
"mvaug-model736|MVAug (released model_736 predictions)|M. Engilberge, H. Shi, Z. Wang, P. Fua. Two-level Data Augmentation for Calibrated Multi-view Detection. WACV 2023. arXiv:2210.10756.|cvlab-epfl/MVAug@e24e10c0853f1cf82cafc8249d45a275751e67d2:detection_results/model_736/model_736_epoch_6_pred_0.txt|images|$P/mvaug_wildtrack/model_736_epoch_6_pred_0.txt --format mvaug $WT"
)
# the MvCHM baseline's own predictions (mvbench baseline predict; see docs/baseline.md), kept in
# leaderboard/predictions/ because they are mvbench outputs, not released files
BL=leaderboard/predictions
BL_CITE="mvbench reference re-implementation of MvCHM (Ma et al., ACCV 2024), docs/baseline.md"
BL_INPUTS="GT boxes + noise"
BL_NOTE="geometry only (no images here): boxes = the annotated boxes with the oracle noise model (4 px edges, 10 % misses, 5 % false boxes), cpu config, 6 epochs, seed 0; not a detector-based result"
RUNS+=(
"mvbench-mvchm-baseline-learned|mvbench MvCHM baseline (learned standing points)|$BL_CITE|$BL_NOTE|$BL_INPUTS|$BL/mvbench-mvchm-baseline-learned-wildtrack.txt --format mvdet $WT"
"mvbench-mvchm-baseline-bottom|mvbench MvCHM baseline (box-bottom standing points)|$BL_CITE|$BL_NOTE|$BL_INPUTS|$BL/mvbench-mvchm-baseline-bottom-wildtrack.txt --format mvdet $WT"
)
MVX_RUNS=(
"mvdet-early-mvx|MVDet (early MultiviewX model, devkit test.txt)|Y. Hou, L. Zheng, S. Gould. Multiview Detection with Feature Perspective Transformation. ECCV 2020. arXiv:2007.07247.|hou-yz/MVDet@6ce4b262f39ea2bb5e14d83a26e59829091aa24f:multiview_detector/evaluation/motchallenge-devkit/test.txt, an early weak model committed in 2020-03; not the paper's 83.9|images|$P/mvdet_multiviewx_early/test.txt --format mvdet --gt $P/mvdet_multiviewx_early/gt.txt --dataset multiviewx"
)

add_run() {  # name label citation note inputs board mode eval-args...
  local name=$1 label=$2 citation=$3 note=$4 inputs=$5 board=$6 mode=$7; shift 7
  local json="$OUT/$name-$board-$mode.json"
  # shellcheck disable=SC2068
  mvbench eval $@ --compat "$mode" --json "$json" --quiet
  mvbench leaderboard add "$json" --board "$board" --name "$name-$board-$mode" --label "$label" \
    --citation "$citation" --note "$note" --inputs "$inputs" --no-render $FORCE
}

for spec in "${RUNS[@]}"; do
  IFS='|' read -r name label citation note inputs args <<<"$spec"
  for mode in strict matlab; do
    add_run "$name" "$label" "$citation" "$note" "$inputs" wildtrack-nomask "$mode" $args
    add_run "$name" "$label" "$citation" "$note" "$inputs" wildtrack-border "$mode" $args $MASK
  done
done
for spec in "${MVX_RUNS[@]}"; do
  IFS='|' read -r name label citation note inputs args <<<"$spec"
  for mode in strict matlab; do
    add_run "$name" "$label" "$citation" "$note" "$inputs" multiviewx "$mode" $args
  done
done
mvbench leaderboard
