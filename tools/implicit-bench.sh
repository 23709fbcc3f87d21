#!/usr/bin/env bash
# Pinned steel-wire pendulum (L = 2 m, d = 1 mm, E = 200 GPa, rho = 7850 kg/m^3, bending on,
# released horizontally under g): wall time per simulated second of the explicit and the
# implicit integrator side by side (same machine, same run), and the implicit tip
# position at t = 1 s against the implicit run at h/4 (the converged reference: the tip
# moves by ~1/10 per halving of h, see README).
#
# usage: tools/implicit-bench.sh [ELEMENTS...]   (default 16 64 256 1024)
# Env: H (implicit step, default 5e-5), SPAN_E (explicit span timed, default 0.002 s),
# FULL=1 runs the implicit over 1 s and its reference (tip error); otherwise 0.05 s timed.
set -euo pipefail
BIN=${BIN:-target/release/hoopsim}
H=${H:-5e-5}
SPAN_E=${SPAN_E:-0.002}
FULL=${FULL:-0}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
scenario() { # elements integrator
cat <<TOML
[simulation]
duration = 1.0
gravity = [0.0, 0.0, -9.81]
integrator = "$2"
[simulation.implicit]
dt = $H
[output]
interval = 0.01
positions_interval = 0
scene_interval = 0
[[material]]
name = "steel"
youngs_modulus = 200e9
density = 7850.0
diameter = 1e-3
[[group]]
name = "wire"
material = "steel"
bending = true
[[node]]
name = "root"
position = [0.0, 0.0, 0.0]
[[node]]
name = "tip"
position = [2.0, 0.0, 0.0]
[[cable]]
name = "wire"
group = "wire"
points = ["root", "tip"]
elements = $1
[[pin]]
node = "root"
[[probe]]
name = "tip"
node = "tip"
TOML
}
wall() { grep '^wall time' | awk '{print $3}'; }
tip() { # mcap -> "x z" at the last record
  "$BIN" export "$1" --csv "$1.csv" >/dev/null
  tail -1 "$1.csv/probe.tip.csv" | awk -F, '{print $2, $4}'
}
printf "%8s %14s %14s %8s %s\n" elements "explicit s/s" "implicit s/s" ratio "tip error [m] (FULL=1)"
for n in "${@:-16 64 256 1024}"; do
  for n1 in $n; do
    scenario "$n1" explicit > "$DIR/e.toml"
    scenario "$n1" implicit > "$DIR/i.toml"
    we=$("$BIN" run "$DIR/e.toml" --until "$SPAN_E" --no-record 2>&1 | wall)
    if [ "$FULL" = 1 ]; then
      wi=$("$BIN" run "$DIR/i.toml" --out "$DIR/i.mcap" 2>&1 | wall)
      href=$(python3 -c "print($H/4)")
      "$BIN" run "$DIR/i.toml" --dt "$href" --out "$DIR/r.mcap" >/dev/null 2>&1
      err=$(python3 -c "import sys; a=list(map(float,'$(tip "$DIR/i.mcap")'.split())); b=list(map(float,'$(tip "$DIR/r.mcap")'.split())); print('%.2e' % ((a[0]-b[0])**2+(a[1]-b[1])**2)**0.5)")
      si=1.0
    else
      wi=$("$BIN" run "$DIR/i.toml" --until 0.05 --no-record 2>&1 | wall)
      err="-"
      si=0.05
    fi
    python3 -c "e=$we/$SPAN_E; i=$wi/$si; print('%8d %14.3f %14.3f %8.1f %s' % ($n1, e, i, e/i, '$err'))"
  done
done
