#!/usr/bin/env bash
# Pinned steel-wire pendulum (scenarios/steel_pendulum.toml; L = 2 m, d = 1 mm, E = 200 GPa, rho = 7850 kg/m^3, bending on,
# released horizontally under g): wall time per simulated second of the explicit and the
# implicit integrator side by side (same machine, same run), and the implicit tip
# position at t = 1 s against the implicit run at h/4 (the converged reference: the tip
# moves by ~1/10 per halving of h, see README).
#
# usage: tools/implicit-bench.sh [ELEMENTS...]   (default 16 64 256 1024)
# Env: H (implicit step, default 5e-5), SPAN_E (explicit span timed; default by size so
# each row takes seconds, not hours: 1 s at 16 elements, 0.5 s at 64, 0.05 s at 256,
# 0.004 s above; the explicit cost per simulated second is constant in time),
# FULL=1 runs the implicit over 1 s and its reference (tip error); otherwise 0.05 s timed.
# Each figure is printed as wall and CPU (user + sys) seconds per simulated second, with
# the load average at the start of the row (the machine is shared: wall alone misleads).
set -euo pipefail
BIN=${BIN:-target/release/hoopsim}
H=${H:-5e-5}
SPAN_E=${SPAN_E:-}
FULL=${FULL:-0}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
# The shipped case with this row's element count, integrator and implicit step.
scenario() { # elements integrator
  sed -e "s/^elements = .*/elements = $1/" -e "s/^integrator = .*/integrator = \"$2\"/" \
    -e "s/^dt = .*/dt = $H/" "$(dirname "$0")/../scenarios/steel_pendulum.toml"
}
# timed CMD...: runs CMD, prints "wall cpu" in seconds (GNU time), CMD's output dropped.
timed() {
  /usr/bin/time -f "%e %U %S" -o "$DIR/t" "$@" >/dev/null 2>&1
  awk '{print $1, $2 + $3}' "$DIR/t"
}
tip() { # mcap -> "x z" at the last record
  "$BIN" export "$1" --csv "$1.csv" >/dev/null
  tail -1 "$1.csv/probe.tip.csv" | awk -F, '{print $2, $4}'
}
printf "%8s %8s %22s %22s %12s %8s %s\n" elements "span_e" "explicit wall/cpu s/s" "implicit wall/cpu s/s" "ratio (cpu)" load "tip error [m] (FULL=1)"
for n in "${@:-16 64 256 1024}"; do
  for n1 in $n; do
    load=$(cut -d' ' -f1 /proc/loadavg)
    span=${SPAN_E:-$( [ "$n1" -le 16 ] && echo 1.0 || { [ "$n1" -le 64 ] && echo 0.5; } || { [ "$n1" -le 256 ] && echo 0.05; } || echo 0.004 )}
    scenario "$n1" explicit > "$DIR/e.toml"
    scenario "$n1" implicit > "$DIR/i.toml"
    read -r we ce < <(timed "$BIN" run "$DIR/e.toml" --until "$span" --no-record)
    if [ "$FULL" = 1 ]; then
      read -r wi ci < <(timed "$BIN" run "$DIR/i.toml" --out "$DIR/i.mcap")
      href=$(python3 -c "print($H/4)")
      "$BIN" run "$DIR/i.toml" --dt "$href" --out "$DIR/r.mcap" >/dev/null 2>&1
      err=$(python3 -c "a=list(map(float,'$(tip "$DIR/i.mcap")'.split())); b=list(map(float,'$(tip "$DIR/r.mcap")'.split())); print('%.2e' % ((a[0]-b[0])**2+(a[1]-b[1])**2)**0.5)")
      si=1.0
    else
      read -r wi ci < <(timed "$BIN" run "$DIR/i.toml" --until 0.05 --no-record)
      err="-"
      si=0.05
    fi
    python3 -c "e=($we/$span, $ce/$span); i=($wi/$si, $ci/$si); print('%8d %8s %10.3f / %9.3f %10.3f / %9.3f %12.1f %8s %s' % ($n1, '$span', e[0], e[1], i[0], i[1], e[1]/i[1], '$load', '$err'))"
  done
done
