#!/bin/bash
# usage: adjk_jacobian_ab.sh TREE_BEFORE TREE_AFTER  (trees alternated; grid runners stopped meanwhile; venv active)

PIDS=$(pgrep -f "paper_repro.run|bench_constraints"); kill -STOP $PIDS
trap 'kill -CONT $PIDS' EXIT
echo "# $(date -u +%FT%TZ) grid runners stopped; trees $*; one block thread"
for n in 100 300; do for r in 1 2; do for tree in "$@"; do
  echo "## N $n round $r tree $tree"
  PYTHONPATH=$tree AEPILCO_THREADS=1 python "$(dirname "$0")/jac_calls_probe.py" $n 2>&1 | grep -v "^build\|Warn" | sed 's/instructions;.*/instructions/'
done; done; done
