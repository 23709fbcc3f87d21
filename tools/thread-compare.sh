#!/usr/bin/env bash
# 1 thread against 2 on an antenna deployment, interleaved: N rounds, the best deployment
# wall time of each (from the run summary's "wall time" line), and their ratio.
# usage: tools/thread-compare.sh N [SCENARIO] [run options...]
#   tools/thread-compare.sh 5
#   tools/thread-compare.sh 2 scenarios/jiang2020.toml --until 0.5 --set net.subdivision=12
# Run it on an idle machine (the ratio means little under load) from the repository root,
# after `cargo build --release`.
set -euo pipefail
n=${1:?rounds}
shift
scenario=scenarios/jiang2020.toml
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then
  scenario=$1
  shift
fi
for _ in $(seq "$n"); do
  for t in 1 2; do
    d=$(./target/release/hoopsim run "$scenario" --no-record --set simulation.threads=$t "$@" 2>&1 |
      grep "wall time" | sed 's/.*deployment \([0-9.]*\) s.*/\1/')
    echo "$t $d"
  done
done | awk '{ if (!($1 in m) || $2 < m[$1]) m[$1] = $2 }
  END { printf "best deployment wall: 1 thread %s s, 2 threads %s s, 2 threads %.2fx faster\n", m[1], m[2], m[1] / m[2] }'
