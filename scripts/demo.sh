#!/usr/bin/env bash
# The main job on the bundled corpus (never on ../shared): validate, describe, convert, split, train, predict.
set -euo pipefail
cd "$(dirname "$0")/.."
TAGE=${TAGE:-.venv/bin/tage}
CORPUS=corpora/household/corpus
OUT=demo-output
rm -rf "$OUT"; mkdir -p "$OUT"

echo "== 1. validate the bundled corpus"
"$TAGE" validate "$CORPUS"
echo "== 2. statistics"
"$TAGE" stats "$CORPUS"
echo "== 3. export to the tagE release CSV format and import it back"
"$TAGE" export tage-release "$CORPUS" -o "$OUT/release-csv"
"$TAGE" import tage-release "$OUT/release-csv" -o "$OUT/reimported"
"$TAGE" validate "$OUT/reimported" --errors-only
