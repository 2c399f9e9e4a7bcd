#!/usr/bin/env bash
# Copies the evaluation that `make demo` printed into the docs (nothing here is typed by hand).
# Run from the repository root after `make demo` (outputs in demo_out/):
#   bash docs/examples/regenerate_demo.sh
set -euo pipefail
OUT=${OUT:-demo_out}
cp "$OUT/evaluate/evaluate.md" docs/examples/demo_evaluate.md
cp "$OUT/evaluate/evaluate.png" docs/images/demo_evaluate.png
echo "copied $OUT/evaluate/evaluate.md and evaluate.png"
