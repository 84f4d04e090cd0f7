#!/usr/bin/env bash
# The main job on the bundled corpus (never on ../shared): validate, describe, convert, split, re-ground,
# export, train, evaluate, predict. Takes about three minutes on two CPU cores.
#
#   scripts/demo.sh [OUTPUT-FOLDER]     (or TAGE_DEMO_OUT=FOLDER; default: demo-output/ in the checkout)
#
# The output folder is emptied first, so the script only empties one it wrote itself (it leaves a
# .tage-demo marker there) or the default demo-output/; any other non-empty folder is refused.
set -euo pipefail
OUT=${1:-${TAGE_DEMO_OUT:-}}
if [[ -n "$OUT" && "$OUT" != /* ]]; then OUT="$PWD/$OUT"; fi  # relative to where it was called from
cd "$(dirname "$0")/.."
OUT=${OUT:-demo-output}
TAGE=${TAGE:-.venv/bin/tage}
CORPUS=corpora/household/corpus
if [[ -d "$OUT" && -n "$(ls -A "$OUT")" && ! -e "$OUT/.tage-demo" && "$OUT" != demo-output ]]; then
    echo "error: $OUT is not empty and is not a folder this demo wrote (no .tage-demo in it);" \
         "name a new or empty folder" >&2
    exit 2
fi
rm -rf "$OUT"; mkdir -p "$OUT"; : > "$OUT/.tage-demo"

echo "== 1. validate the bundled corpus"
"$TAGE" validate "$CORPUS"
echo "== 2. statistics"
"$TAGE" stats "$CORPUS"
echo "== 3. export to the tagE release CSV format and import it back"
"$TAGE" export tage-release "$CORPUS" -o "$OUT/release-csv"
"$TAGE" import tage-release "$OUT/release-csv" -o "$OUT/reimported" --name household
"$TAGE" validate "$OUT/reimported" --errors-only
echo "== 4. re-split with stratification and a lexical-overlap ceiling on the test split"
"$TAGE" split "$CORPUS" --ratios 0.6,0.1,0.3 --seed 0 --max-overlap test=0.6 -o "$OUT/split"
echo "== 5. ground the arguments against another detector vocabulary (ALFRED's objects)"
"$TAGE" ground "$CORPUS" --vocab alfred-objects -o "$OUT/alfred-grounded" --show 3
echo "== 6. exports for other tools"
"$TAGE" export seq2seq "$CORPUS" -o "$OUT/seq2seq"
"$TAGE" export conll "$CORPUS" -o "$OUT/conll"
"$TAGE" export spacy "$CORPUS" -o "$OUT/spacy"
echo "== 7. train the tagE model on the bundled corpus (a short CPU run; the full recipe is in docs/model.md)"
"$TAGE" train --config tage_model/configs/tage.toml train.corpus="$CORPUS" train.out="$OUT/model" \
    train.epochs=15 train.schedule=constant train.warmup_steps=0 train.progress=false  # 9 steps an epoch:
# this short a run learns more at a constant rate than with the recipe's decay to 0 (dev F1 0.75 against 0.61)
echo "== 8. evaluate on its test split, and parse a new instruction"
# averaged/: the run's model under tage.toml's train.result (the mean of the last 6 epochs' weights)
"$TAGE" evaluate --model "$OUT/model/averaged" --gold "$CORPUS" --split test --json > "$OUT/evaluation.json"
"$TAGE" predict -m "$OUT/model/averaged" "pick up the red cup and put it in the sink"
echo "demo finished: everything it wrote is in $OUT/"
