#!/bin/bash
# usage: jg_ab.sh SYSTEM N ROUNDS TREE ...  (grid runners stopped meanwhile; venv active)
sys=$1; n=$2; rounds=$3; shift 3
PIDS=$(pgrep -f paper_repro.run); kill -STOP $PIDS
for r in $(seq $rounds); do for t in 1 2; do for tree in "$@"; do
  echo -n "$tree r$r "; PYTHONPATH=$tree REP=${REP:-3} AEPILCO_THREADS=$t OMP_NUM_THREADS=1 python "$(dirname "$0")/jg_probe.py" $sys $n
done; done; done
kill -CONT $PIDS
