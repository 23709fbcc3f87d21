#!/usr/bin/env bash
# Explicit-step lever measured: simulation.mass_scaling_dt on the real 12 m antenna
# (scenarios/astromesh12m.toml) against the unscaled run, over a short span of the
# deployment. Prints one markdown table: per target step, the stable step reached, the
# substeps and wall time of the span (fold excluded), the added mass per group, the peak
# tension per group, the energy residual, cells locked and lock times.
#
#   tools/mass-scaling.sh [--subdivision M] [--substeps K] [--span SECONDS] [--targets "T1 T2 ..."]
#
# Defaults: the CI-sized coarse net (subdivision 4, 1465 elements, with the 50 rad/s test
# fold and 2 ms settling of tests/cli/scale.rs), coupling.substeps 1 (kept from when the
# truss macro step bound, 4.3e-5 s with the hinge damping explicit, capped the step at
# H / K; it is 2.4 ms now and the net's bound sets the step at any K), span 0.05 s,
# targets 3e-5 and 4e-5 s. A case that diverges (exit 3) is a row of the table (`run`
# says so), not the end of the script.
# One worker thread (bit-identical to any thread count; on a loaded machine a 2-thread
# team waits a time slice at each barrier). Needs python3. HOOPSIM_BIN=path skips the build.
set -euo pipefail
cd "$(dirname "$0")/.."
sub=4; substeps=1; span=0.05; targets="3e-5 4e-5"
while [ $# -gt 0 ]; do
  case "$1" in
    --subdivision) sub="$2"; shift 2 ;;
    --substeps) substeps="$2"; shift 2 ;;
    --span) span="$2"; shift 2 ;;
    --targets) targets="$2"; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
export CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-1}
bin=${HOOPSIM_BIN:-}   # a prebuilt binary, or build one
if [ -z "$bin" ]; then cargo build --release --quiet; bin=target/release/hoopsim; fi
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
sed -e "s/subdivision = 19/subdivision = $sub/" -e 's/rate = 1.0/rate = 50.0/' \
    -e 's/settle = 0.3/settle = 0.002/' -e "s/^substeps = 10/substeps = $substeps/" \
    scenarios/astromesh12m.toml > "$work/base.toml"
for t in none $targets; do
  f="$work/$t.toml"
  if [ "$t" = none ]; then cp "$work/base.toml" "$f"
  else sed "s/^mass = \"lumped\"/mass = \"lumped\"\nmass_scaling_dt = $t/" "$work/base.toml" > "$f"; fi
  "$bin" check "$f" --set simulation.threads=1 > "$work/$t.check" 2>&1
  rc=0
  "$bin" run "$f" --no-record --no-fold-cache --threads 1 --until "$span" --json \
    > "$work/$t.json" 2> "$work/$t.err" || rc=$?
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 3 ]; then cat "$work/$t.err" >&2; exit "$rc"; fi
done
python3 - "$work" "$span" none $targets <<'PY'
import json, re, sys
work, span, cases = sys.argv[1], sys.argv[2], sys.argv[3:]
print(f"span {span} s of the deployment after the fold; one thread; {open(work + '/none.err').readline().strip()}\n")
rows = []
for t in cases:
    j = json.load(open(f"{work}/{t}.json"))
    chk = open(f"{work}/{t}.check").read()
    err = open(f"{work}/{t}.err").read()
    dt = float(re.search(r"dt = ([0-9.e+-]+) s \((\d+) steps\)", err).group(1))
    steps = int(re.search(r"dt = [0-9.e+-]+ s \((\d+) steps\)", err).group(1))
    m = re.search(r"wall time\s+([0-9.]+) s \(fold ([0-9.]+) s, deployment ([0-9.]+) s\)", err)
    fold, dep = float(m.group(2)), float(m.group(3))
    added = {g: float(a) for g, a in re.findall(r"mass scaling\s+group (\S+): rhoA x \S+ \(own bound \S+ s\), added (\S+) kg", chk)}
    bound = re.search(r"stable dt bound\s+(\S+) s \(omega_max \S+ rad/s, set by (.*)\)$", chk, re.M)
    peaks = {g["name"]: g["peak_tension_n"] for g in j["groups"]}
    locked = sum(1 for x in j["lock_times_s"] if x is not None)
    first = min([x for x in j["lock_times_s"] if x is not None], default=None)
    rows.append((t, dt, bound.group(2), steps, fold, dep, added, peaks, j["energy_residual_relative"], locked, first, j["run"]))
groups = list(rows[0][7].keys())
print("| target | dt [s] (set by) | substeps | fold / span wall [s] | added mass [kg] | " + " | ".join(f"peak {g} [N]" for g in groups) + " | energy residual / scale | locked (first) | run |")
print("| --- | --- | ---: | ---: | --- | " + " | ".join("---:" for _ in groups) + " | ---: | --- | --- |")
base = rows[0]
for t, dt, by, steps, fold, dep, added, peaks, res, locked, first, run in rows:
    add = ", ".join(f"{g} {a:.3f}" for g, a in added.items()) or "-"
    pk = " | ".join(f"{peaks[g]:.1f} ({100*(peaks[g]/base[7][g]-1):+.1f}%)" if t != "none" else f"{peaks[g]:.1f}" for g in groups)
    fl = f"{first:.4f} s" if first is not None else "-"
    print(f"| {t} | {dt:.3e} ({by}) | {steps} | {fold:.1f} / {dep:.1f} | {add} | {pk} | {res:+.2e} | {locked} ({fl}) | {run} |")
PY
