#!/bin/sh
# issue 26 (docs/performance.md, "The first run"): a first run from a fresh numba cache,
# the runs after it and a first sweep, this tree and another (main) in turn, two rounds;
# then, each in a fresh cache again, a first Controller and its first step, and a first
# small sweep (2 runs of 20 s) and a first 21 x 21 sweep as the very first command
# usage: sh bench/first_run.sh MAIN_SRC  (the src folder of the tree to compare with)
set -u
here=$(cd "$(dirname "$0")/.." && pwd)
base_src=$1
out=$(mktemp -d)
cd "$out"
PY=${PYTHON:-python}
export PYTHONDONTWRITEBYTECODE=1
for round in 1 2; do
  for tree in this main; do
    if [ $tree = this ]; then SRC=$here/src; else SRC=$base_src; fi
    D=$(mktemp -d)
    echo "== round $round $tree cold simulate --json --plot"
    NUMBA_CACHE_DIR=$D PYTHONPATH=$SRC /usr/bin/time -f "TIME %e wall %U user %S sys" $PY -m ntrailer.cli simulate --json m_$tree.json --plot m_$tree.png 2>&1 | grep -v "^  "
    # let a background compile end before the next measurement
    while ls $D/ntrailer/*/compiling.pid >/dev/null 2>&1; do sleep 2; done
    echo "== round $round $tree warm simulate --json --plot"
    NUMBA_CACHE_DIR=$D PYTHONPATH=$SRC /usr/bin/time -f "TIME %e wall %U user %S sys" $PY -m ntrailer.cli simulate --json m_$tree.json --plot m_$tree.png 2>&1 | grep -v "^  "
    echo "== round $round $tree warm simulate -q"
    NUMBA_CACHE_DIR=$D PYTHONPATH=$SRC /usr/bin/time -f "TIME %e wall %U user %S sys" $PY -m ntrailer.cli simulate -q 2>&1
    echo "== round $round $tree sweep 21x21 after the first simulate"
    NUMBA_CACHE_DIR=$D PYTHONPATH=$SRC /usr/bin/time -f "TIME %e wall %U user %S sys" $PY -m ntrailer.cli sweep -q --out sw_$tree$round --grid "x=-2:2:21,y=-2:2:21,theta=0" --duration 20 2>&1
    ls -la m_$tree.json | awk '{print "JSON", $5}'
    uptime
  done
done
ctl='import ntrailer as nt; c = nt.Controller(); print(c.step(0.0, list(nt.default_initial(3))))'
for tree in this main; do
  if [ $tree = this ]; then SRC=$here/src; else SRC=$base_src; fi
  for first in controller small big; do
    D=$(mktemp -d)
    echo "== $tree first $first in a fresh cache"
    case $first in
      controller) NUMBA_CACHE_DIR=$D PYTHONPATH=$SRC /usr/bin/time -f "TIME %e wall %U user %S sys" $PY -c "$ctl" 2>&1 | cut -c1-160 ;;
      small) NUMBA_CACHE_DIR=$D PYTHONPATH=$SRC /usr/bin/time -f "TIME %e wall %U user %S sys" $PY -m ntrailer.cli sweep -q --out s_$tree --grid "x=1:2:2,y=0.5" --duration 20 2>&1 | cut -c1-160 ;;
      big) NUMBA_CACHE_DIR=$D PYTHONPATH=$SRC /usr/bin/time -f "TIME %e wall %U user %S sys" $PY -m ntrailer.cli sweep -q --out b_$tree --grid "x=-2:2:21,y=-2:2:21,theta=0" --duration 20 2>&1 | cut -c1-160 ;;
    esac
    while ls $D/ntrailer/*/compiling.pid >/dev/null 2>&1; do sleep 2; done
    uptime
  done
done
