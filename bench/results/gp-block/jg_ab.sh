#!/bin/bash
# usage: ab.sh SYSTEM N ROUNDS tree...
. /work/venv/bin/activate
sys=$1; n=$2; rounds=$3; shift 3
PIDS=$(pgrep -f paper_repro.run); kill -STOP $PIDS
for r in $(seq $rounds); do for t in 1 2; do for tree in "$@"; do
  echo -n "$tree r$r "; PYTHONPATH=$tree REP=${REP:-3} AEPILCO_THREADS=$t OMP_NUM_THREADS=1 python /tmp/prof/probe.py $sys $n
done; done; done
kill -CONT $PIDS
