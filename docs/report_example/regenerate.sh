#!/usr/bin/env bash
# Regenerates every file of docs/report_example/ and docs/images/figure2_fixture.png from
# commands (nothing here is typed by hand). Run from the repository root:
#   bash docs/report_example/regenerate.sh
# WORK holds the synthetic datasets and builds (about 1.5 GB); SAMPLERS and SIZES pick what
# the builds contain (the committed example: all five samplers, the default sizes).
set -euo pipefail
WORK=${WORK:-/tmp/trajset_report_example}
PY=${PY:-python}
SAMPLERS=${SAMPLERS:-metric random random-threshold rids covernet}
SIZES=${SIZES:-}  # empty: the default sizes 1k, 1.5k, 2k, 2.5k, 3k, 4k, 5k
DOCS=docs/report_example
FIXTURE=${TRAJSET_AV2_FIXTURES:-../shared/fixtures/av2}/forecasting
mkdir -p "$WORK" "$DOCS"

for n in 3000 15000; do
  data="$WORK/synth$n" sets="$WORK/sets$n" rep="$WORK/report$n"
  [ -d "$data" ] || $PY -m trajset_ros.cli synth "$data" --scenes "$n" --seed 0 --workers 2
  # shellcheck disable=SC2086
  $PY -m trajset_ros.cli build "$data" --out "$sets" --workers 2 --samplers $SAMPLERS \
    ${SIZES:+--sizes $SIZES} --no-progress
  $PY -m trajset_ros.cli report "$sets" --out "$rep"
  mkdir -p "$DOCS/synth$n"
  for t in claims degenerate table1 table2 table3 table4 fidelity; do
    cp "$rep/$t.md" "$DOCS/synth$n/$t.md"
  done
done
$PY -m trajset_ros.cli classify "$FIXTURE" --plot docs/images/figure2_fixture.png
