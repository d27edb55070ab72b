#!/usr/bin/env bash
# Every output of a broad set of mvbench commands, for checking that a refactoring changes no byte:
#   bash tools/studies/output_snapshot.sh OUT_DIR            (run from the repository root)
# then the same on the other checkout and `diff -r` the two folders (paths are written as CODE, OUT, CODE-REL).
# Covers eval (strict, pyeval, matlab, mask + sweep, MultiviewX, scored: --score-column, --threshold,
# --threshold-from; error cases), eval --track (strict, motmetrics, a GT file), track, and the
# leaderboard's check and rendering; JSON documents are re-written with sorted keys, without the version.
set -u
OUT=$(mkdir -p "$1" && cd "$1" && pwd); rm -rf "${OUT:?}"/*
CODE=$PWD
export MVBENCH_DATA="${MVBENCH_DATA:-$CODE/tests/data}"
D=$MVBENCH_DATA; W=$D/wildtrack; P=$D/predictions; L=leaderboard/predictions
m() { python3 -m mvbench "$@"; echo "rc=$?"; }
awk '{printf "%s %s %s %.4f\n", $1, $2, $3, ((NR*7919)%1000)/1000}' $P/mvdet_wildtrack/test-demo.txt > "$OUT/scored.txt"
m eval $P/mvdet_wildtrack/test-demo.txt $P/mvchm_wildtrack/all_res.txt@mvchm --root $W --json "$OUT/a.json" --csv "$OUT/a.csv" --per-frame "$OUT/a.pf.csv" --bootstrap 300 > "$OUT/a.txt" 2>&1
m eval $P/mvdet_wildtrack/test-demo.txt --gt $P/mvdet_wildtrack/gt-demo.txt --dataset wildtrack --compat pyeval --json "$OUT/b.json" > "$OUT/b.txt" 2>&1
m eval $P/mvdet_wildtrack/test-demo.txt --gt $P/mvdet_wildtrack/gt-demo.txt --dataset wildtrack --compat matlab --json "$OUT/c.json" > "$OUT/c.txt" 2>&1
m eval $P/mvdet_wildtrack/test-demo.txt --root $W --mask --sweep 0.25:1.0:0.25 --json "$OUT/d.json" > "$OUT/d.txt" 2>&1
m eval $P/mvdet_multiviewx_early/test.txt --dataset multiviewx --gt $P/mvdet_multiviewx_early/gt.txt --format mvdet --bootstrap 0 --json "$OUT/e.json" > "$OUT/e.txt" 2>&1
m eval "$OUT/scored.txt" --root $W --score-column 4 --json "$OUT/f.json" --bootstrap 100 > "$OUT/f.txt" 2>&1
m eval "$OUT/scored.txt" --root $W --score-column 4 --threshold 0.3 --json "$OUT/g.json" --bootstrap 0 > "$OUT/g.txt" 2>&1
m eval "$OUT/scored.txt" --root $W --score-column 4 --threshold-from "$OUT/scored.txt" --bootstrap 0 > "$OUT/h.txt" 2>&1
m eval $P/mvdet_wildtrack/test-demo.txt --root $W --axes yx > "$OUT/i.txt" 2>&1
m eval $P/mvdet_wildtrack/test-demo.txt --root $W --ci 120 > "$OUT/j.txt" 2>&1
m eval $P/mvdet_wildtrack/test-demo.txt --root $W --split train --bootstrap 0 > "$OUT/k.txt" 2>&1
m eval $P/mvdet_wildtrack/test-demo.txt --root $W --split train --allow-extra-frames --bootstrap 0 --json "$OUT/l.json" > "$OUT/l.txt" 2>&1
m eval --track $L/mvdet-demo-wildtrack.tracks.csv $L/mvchm-all-res-wildtrack.tracks.csv --root $W --json "$OUT/ta.json" --csv "$OUT/ta.csv" --per-frame "$OUT/ta.pf.csv" --bootstrap 200 > "$OUT/ta.txt" 2>&1
m eval --track $L/mvdet-demo-wildtrack.tracks.csv --root $W --split all --bootstrap 0 --json "$OUT/tb.json" > "$OUT/tb.txt" 2>&1
m eval --track $L/mvdet-demo-wildtrack.tracks.csv --root $W --compat motmetrics --json "$OUT/tc.json" > "$OUT/tc.txt" 2>&1
m track $L/mvbench-mvchm-baseline-bottom-wildtrack.txt --root $W --out "$OUT/t.csv" > "$OUT/t.txt" 2>&1
m eval --track "$OUT/t.csv" --gt $L/mvdet-demo-wildtrack.tracks.csv --dataset wildtrack --json "$OUT/td.json" --bootstrap 100 > "$OUT/td.txt" 2>&1
m eval --track "$OUT/t.csv" --gt $L/mvdet-demo-wildtrack.tracks.csv --dataset wildtrack --split test --compat motmetrics > "$OUT/te.txt" 2>&1
m eval --track "$OUT/t.csv" --root $W --radius 0 > "$OUT/tf.txt" 2>&1
m eval --track "$OUT/t.csv" --root $W --axes yx > "$OUT/tg.txt" 2>&1
m leaderboard check > "$OUT/lb.txt" 2>&1
m leaderboard --out "$OUT/lb" --no-chart > "$OUT/lbr.txt" 2>&1
for f in "$OUT"/*.json; do python3 - "$f" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); d.pop("mvbench_version", None)
json.dump(d, open(sys.argv[1], "w"), indent=1, sort_keys=True)
PY
done
REL=$(python3 -c "import os, sys; print(os.path.relpath(sys.argv[1], sys.argv[2]))" "$CODE" "$OUT/lb")
grep -rlF "$REL/" "$OUT" | xargs -r sed -i "s#$REL/#CODE-REL/#g"     # the rendering's links to the runs
grep -rlF "$OUT" "$OUT" | xargs -r sed -i "s#$OUT#OUT#g"
grep -rlF "$CODE" "$OUT" | xargs -r sed -i "s#$CODE#CODE#g"
echo "wrote $(find "$OUT" -type f | wc -l) files to $OUT"
