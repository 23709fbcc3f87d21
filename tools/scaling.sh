#!/usr/bin/env bash
# Scaling table of every stage (README "Scaling"): jiang2020 refined to ~1e3, 1e4, 1e5
# and 2e5 elements (net.subdivision 5, 15, 49, 69).
# Static stages (parse, generation, form-finding, validation, model build, mass and
# stable step, the whole check): examples/scaling_stages, wall time and peak RSS per
# stage. Time-stepping stages: the fold and the first macro steps of the deployment, each
# a fixed 50 macro steps (500 net substeps) so that the figures are cost per step (the
# number of steps per simulated second grows with refinement as the CFL bound requires;
# that is physics, not an algorithm). Peak RSS of those two from /usr/bin/time.
# Usage: tools/scaling.sh [subdivision...]   (default: 5 15 49 69)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin hoopsim --example scaling_stages
bin=target/release/hoopsim
stages=target/release/examples/scaling_stages
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
subs=("$@")
[ ${#subs[@]} -gt 0 ] || subs=(5 15 49 69)
printf '%-8s %-9s %-36s %10s %10s\n' m elements stage wall_s peak_MiB
for m in "${subs[@]}"; do
  f="$dir/j$m.toml"
  # duration 0.4 s, fold rate 10 rad/s, no settling: at m = 69 the rim ties set dt =
  # 4.1e-11 s, and the shipped 7 s run and 1 rad/s fold with 0.3 s settling would need
  # 1.7e11 and 4.4e10 substeps, beyond the 1e10 that check admits (simulation.duration,
  # fold.rate refused). The static stages do not depend on them; the fold and deployment
  # below set their own rate and run < 0.4 s.
  sed -e "s/^subdivision = 6/subdivision = $m/" -e "s/^duration = 7.0/duration = 0.4/" \
    -e "s/^rate = 1.0/rate = 10.0/" -e "s/^settle = 0.3/settle = 0.0/" \
    scenarios/jiang2020.toml > "$f"
  "$stages" "$f" | python3 -c '
import json, sys
m = sys.argv[1]
rows = [json.loads(l) for l in sys.stdin]
n = max(r["elements"] for r in rows)
for r in rows:
    print("%-8s %-9s %-36s %10.3f %10.1f" % (m, n, r["stage"], r["wall_s"], r["peak_mib"]))
' "$m"
  h=$("$bin" check "$f" 2>/dev/null | sed -n 's/^macro steps.*(H = \([^ ]*\) s.*/\1/p')
  n=$("$bin" check "$f" 2>/dev/null | awk '$1 == "elements" {print $2}')
  # A fold of 50 macro steps: rate = span / (50 H) with no settling.
  span=$(python3 -c "import math; print(math.pi/2 - 0.04908738521234052)")
  rate=$(python3 -c "print($span / (50 * $h))")
  sed -i "s/^rate = .*/rate = $rate/" "$f"
  /usr/bin/time -f "%e %M" -o "$dir/fold.time" "$bin" fold "$f" --out "$dir/fold.state" > "$dir/fold.out" 2>/dev/null
  read -r fw fm < "$dir/fold.time"
  fold_wall=$(sed -n 's/.* in \([0-9.]*\) s wall.*/\1/p' "$dir/fold.out")
  printf '%-8s %-9s %-36s %10.3f %10.1f\n' "$m" "$n" "fold (50 macro steps)" "$fold_wall" "$(python3 -c "print($fm/1024)")"
  until=$(python3 -c "print(50.5 * $h)")
  /usr/bin/time -f "%e %M" -o "$dir/run.time" "$bin" run "$f" --no-record --resume "$dir/fold.state" --until "$until" --threads 1 > "$dir/run.out" 2>/dev/null
  read -r rw rm_ < "$dir/run.time"
  loop=$(awk '$1 == "wall" && $2 == "time" {print $3}' "$dir/run.out")
  rate_es=$(awk '$1 == "element-steps/s" {print $2}' "$dir/run.out")
  printf '%-8s %-9s %-36s %10.3f %10.1f   (%s element-steps/s, 1 thread)\n' "$m" "$n" "deployment (50 macro steps)" "$loop" "$(python3 -c "print($rm_/1024)")" "$rate_es"
done
