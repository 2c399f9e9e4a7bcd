#!/usr/bin/env bash
# Regenerates the figures section of docs/classifier.md (between its "generated" markers) from
# the evaluation's own output; nothing there is typed by hand. Run from the repository root:
#   bash docs/examples/regenerate_classifier.sh
# Environment: PYTHON (default .venv/bin/python), SYNTH_SCENES (2000), JOBS (2), KEEP (a folder
# to keep the generated scenes and windows in; default a temporary folder).
set -euo pipefail
PYTHON=${PYTHON:-.venv/bin/python}
SYNTH_SCENES=${SYNTH_SCENES:-2000}
JOBS=${JOBS:-2}
keep=()
if [[ -n "${KEEP:-}" ]]; then keep=(--keep "$KEEP"); mkdir -p "$KEEP"; fi
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
"$PYTHON" bench/classifier_eval.py --synth "$SYNTH_SCENES" --seed 0 \
  --sensor-log --stride 5 --moving 5 --map-radius 100 --map-radius 50 \
  --jobs "$JOBS" "${keep[@]}" --doc docs/classifier.md
echo "regenerated the figures of docs/classifier.md"
