#!/usr/bin/env bash
# Reproduces the Monte Carlo tables of docs/estimator-comparison.md:
#   bash scripts/estimator-comparison.sh [OUT_DIR] [RUNS] [THREADS]
# (defaults: estimator-comparison-out, 10 runs per cell, all cores). Needs a built build/copterhealth.
# Writes one campaign directory per table under OUT_DIR and OUT_DIR/tables.md.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-estimator-comparison-out}
runs=${2:-10}
threads=${3:-0}
tool=build/copterhealth
[[ -x $tool ]] || { echo "estimator-comparison: build first (bash scripts/test.sh or cmake --build build)" >&2; exit 2; }
campaign() { "$tool" campaign --runs "$runs" --threads "$threads" "$@"; }
for s in paper marginal ramp; do
  # Observation policy x stuck branch, every estimator.
  campaign --scenario "$s" --sweep estimator.stuck_branch=false,true \
    --sweep estimator.policy=drop,inflate,discard --out "$out/policies_$s"
  # The modified IMM's two modifications one at a time (mixed + none is the classic IMM).
  campaign --scenario "$s" --estimators classic_imm,modified_imm \
    --sweep estimator.modified_covariance=mixed,own,mixed-no-spread \
    --sweep estimator.modified_transition_update=none,relabel --out "$out/modifications_$s"
done
# Unit dependence of the policies: the estimators' measurement rows in SI or in cm and degrees.
campaign --scenario paper --estimators classic_imm,modified_imm --sweep estimator.measurement_units=si,cm-deg \
  --sweep estimator.policy=drop,inflate,discard --out "$out/units_paper"
python=$(bash scripts/find-python.sh)
"$python" python/report/campaign_table.py "$out"/policies_* "$out"/modifications_* "$out"/units_paper > "$out/tables.md"
echo "estimator-comparison: tables in $out/tables.md"
