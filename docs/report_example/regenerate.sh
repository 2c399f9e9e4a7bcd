#!/usr/bin/env bash
# Regenerates every file of docs/report_example/ and docs/images/figure2_fixture.png from
# commands (nothing here is typed by hand). Run from the repository root:
#   bash docs/report_example/regenerate.sh
# WORK holds the synthetic datasets and builds (about 2 GB); SAMPLERS and SIZES pick what
# the builds contain (the committed example: all five samplers, the default sizes, the
# paper's two clusters, the default 20% held-out split). A third build, 4,000 scenes with
# --random-seeds 3 at 250, 500 and 1000 (the fidelity review of issue 26), shows the
# pairings and the degenerate sets of a best-of-3 build.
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
  [ -d "$data" ] || $PY -m trajset_ros.cli synth "$data" --scenes "$n" --seed 0 --workers 2 --writer fast
  # shellcheck disable=SC2086
  nice -n 5 $PY -m trajset_ros.cli build "$data" --out "$sets" --workers 2 \
    --samplers $SAMPLERS --clusters paper ${SIZES:+--sizes $SIZES} --no-progress
  $PY -m trajset_ros.cli report "$sets" --out "$rep"
  mkdir -p "$DOCS/synth$n"
  for t in claims degenerate table1 table2 table3 table4 fidelity; do
    cp "$rep/$t.md" "$DOCS/synth$n/$t.md"
  done
done
data="$WORK/synth4000" sets="$WORK/sets4000" rep="$WORK/report4000"
[ -d "$data" ] || $PY -m trajset_ros.cli synth "$data" --scenes 4000 --seed 0 --workers 2 --writer fast
# shellcheck disable=SC2086
nice -n 5 $PY -m trajset_ros.cli build "$data" --out "$sets" --workers 2 --samplers $SAMPLERS \
  --clusters paper --sizes 250 500 1000 --random-seeds 3 --no-progress
$PY -m trajset_ros.cli report "$sets" --out "$rep"
mkdir -p "$DOCS/synth4000_seeds3"
for t in claims degenerate protocol fidelity; do
  cp "$rep/$t.md" "$DOCS/synth4000_seeds3/$t.md"
done
$PY -m trajset_ros.cli classify "$FIXTURE" --plot docs/images/figure2_fixture.png
