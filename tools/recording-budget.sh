#!/usr/bin/env bash
# Recording sizes, cost and memory (README "Recording budget"), with the release binary:
# 1. jiang2020 as shipped (7 s): size, and `bench-recording` (off / scalars+positions /
#    everything, interleaved in one process, best of 3);
# 2. antenna30m coarse (net.subdivision = 3, 841 elements) over its first 10 s: size, and
#    the run loop's wall time with and without recording, side by side;
# 3. jiang2020 refined to 101 713 elements (net.subdivision = 49, dt = 2.1e-9 s): a fast
#    fold of 50 macro steps (as tools/scaling.sh), then 2 macro steps of deployment with
#    recording and without (peak RSS by /usr/bin/time -v); per-message sizes and the
#    extrapolation to 500 s at the default cadence (tools/mcap_sizes.py);
# 4. memory on a long recording: a 100 000-element taut cable with the point cloud at
#    4 frames per step (every frame 1.3 MB), 30 and 90 steps: the peak RSS must not grow
#    with the file.
# Slow on a loaded 2-core machine (the 101 713-element fold: minutes). Usage:
# tools/recording-budget.sh [part...]   (default: 1 2 3 4)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${HOOPSIM_BIN:-$PWD/target/release/hoopsim}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
parts=("$@")
[ ${#parts[@]} -gt 0 ] || parts=(1 2 3 4)
loop_wall() { awk '$1 == "wall" && $2 == "time" {print $3}' "$1"; }
rss() { awk -F': ' '/Maximum resident/ {printf "%.0f MiB", $2 / 1024}' "$1"; }
for part in "${parts[@]}"; do
  case $part in
  1)
    "$bin" run scenarios/jiang2020.toml --no-fold-cache --out "$dir/j.mcap" > "$dir/j.out" 2>/dev/null
    echo "jiang2020: $(stat -c %s "$dir/j.mcap") bytes"
    node tools/mcap-ts/check_mcap.mjs "$dir/j.mcap" | head -1 || true
    "$bin" bench-recording scenarios/jiang2020.toml --repeat 3
    ;;
  2)
    sed "s/^subdivision = .*/subdivision = 3/" scenarios/antenna30m.toml > "$dir/a30.toml"
    (cd "$dir" && "$bin" run a30.toml --until 10 --out a30.mcap > rec.out 2>/dev/null)
    (cd "$dir" && "$bin" run a30.toml --until 10 --no-record > norec.out 2>/dev/null)
    r=$(loop_wall "$dir/rec.out"); n=$(loop_wall "$dir/norec.out")
    echo "antenna30m coarse, 10 s: $(stat -c %s "$dir/a30.mcap") bytes; loop wall $r s recorded, $n s not: ratio $(python3 -c "print(round($r / $n, 3))")"
    ;;
  3)
    f="$dir/j49.toml"
    sed "s/^subdivision = 6/subdivision = 49/" scenarios/jiang2020.toml > "$f"
    h=$("$bin" check "$f" 2>/dev/null | sed -n 's/^macro steps.*(H = \([^ ]*\) s.*/\1/p')
    rate=$(python3 -c "import math; print((math.pi/2 - 0.04908738521234052) / (50 * $h))")
    sed -i "s/^rate = 1.0/rate = $rate/; s/^settle = 0.3/settle = 0.0/" "$f"
    "$bin" check "$f" 2>/dev/null | grep -E "^(elements|nodes|recording cadence)"
    "$bin" fold "$f" --out "$dir/fold.state" > /dev/null 2>&1
    until=$(python3 -c "print(2.5 * $h)")
    /usr/bin/time -v -o "$dir/rec.time" "$bin" run "$f" --resume "$dir/fold.state" --until "$until" --out "$dir/j49.mcap" > "$dir/rec.out" 2>/dev/null
    /usr/bin/time -v -o "$dir/norec.time" "$bin" run "$f" --resume "$dir/fold.state" --until "$until" --no-record > "$dir/norec.out" 2>/dev/null
    echo "101 713 elements, 2 macro steps: loop wall $(loop_wall "$dir/rec.out") s recorded ($(rss "$dir/rec.time") peak), $(loop_wall "$dir/norec.out") s not ($(rss "$dir/norec.time") peak)"
    cloud=$(awk '/recording cadence/ {print $7}' <("$bin" check "$f" 2>/dev/null))
    python3 tools/mcap_sizes.py "$dir/j49.mcap" --extrapolate 500 --positions "$cloud" | tail -1
    python3 tools/mcap_sizes.py "$dir/j49.mcap" --extrapolate 500 --positions "$cloud" --raw | tail -1
    python3 tools/mcap_sizes.py "$dir/j49.mcap" --extrapolate 500 --positions 0.05 | tail -1
    ;;
  4)
    for steps in 30 90; do
      sed "s/^elements = 16/elements = 100000/; s/^duration = .*/duration = 1.0/" scenarios/taut_string.toml > "$dir/cable.toml"
      dt=$("$bin" check "$dir/cable.toml" 2>/dev/null | awk '$1 == "chosen" && $2 == "dt" {print $3}')
      sed -i "s/^duration = .*/duration = $(python3 -c "print(($steps + 0.5) * $dt)")/; s/^interval = .*/interval = $dt/; s/^positions_interval = .*/positions_interval = $(python3 -c "print($dt / 4)")/" "$dir/cable.toml"
      /usr/bin/time -v -o "$dir/c.time" "$bin" run "$dir/cable.toml" --out "$dir/c.mcap" > "$dir/c.out" 2>/dev/null
      echo "100 000-element cable, $steps steps, cloud every dt/4: $(stat -c %s "$dir/c.mcap") bytes, peak RSS $(rss "$dir/c.time"), loop wall $(loop_wall "$dir/c.out") s"
    done
    ;;
  esac
done
