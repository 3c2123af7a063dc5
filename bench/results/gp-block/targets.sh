#!/bin/bash
# Issue 12's J + gradient targets: jg_probe.py ROUNDS times per instance and thread count,
# one process each, with the grid runners stopped (SIGSTOP) meanwhile. venv active.
#   bash bench/results/gp-block/targets.sh ROUNDS > bench/results/gp-block/targets-DATE.txt
rounds=${1:-3}; here=$(dirname "$0")
PIDS=$(pgrep -f "paper_repro.run|bench_constraints"); [ -n "$PIDS" ] && kill -STOP $PIDS
trap '[ -n "$PIDS" ] && kill -CONT $PIDS' EXIT
echo "# $(date -u +%FT%TZ) commit $(git -C "$here" rev-parse --short HEAD)" \
     "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2) family $(grep -m1 'cpu family' /proc/cpuinfo | cut -d: -f2)"
for r in $(seq "$rounds"); do
  for t in 1 2; do
    echo -n "cartpole N 300 r$r: "; REP=60 AEPILCO_THREADS=$t OMP_NUM_THREADS=1 python "$here/jg_probe.py" cartpole 300
    echo -n "cart_double_pendulum N 400 r$r: "; REP=12 AEPILCO_THREADS=$t OMP_NUM_THREADS=1 python "$here/jg_probe.py" cart_double_pendulum 400
  done
done
