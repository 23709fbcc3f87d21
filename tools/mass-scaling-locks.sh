#!/usr/bin/env bash
# Explicit-step lever over a whole deployment: simulation.mass_scaling_dt on jiang2020
# (the paper's antenna, whose step is set by the net: a tie element) run to the end, so
# that every cell locks, against the unscaled run. Prints one markdown table per call:
# per target step, the step reached, substeps, wall time (fold and deployment), added mass
# per group, completion, deployment time (last lock), the largest lock-time change of any
# cell against the unscaled run and whether the lock order is the same, the peak tension
# per group, the energy residual and the front net's best-fit RMS at the end.
#
#   tools/mass-scaling-locks.sh [--modulus E] [--targets "T1 T2 ..."] [--duration S]
#
# --modulus: the net cord's Young's modulus [Pa] (material[0].youngs_modulus; default
# the paper's 12 MPa). A stiffer cord shortens the net's step (c = sqrt(E / rho)), which
# is where mass scaling is meant to pay. --targets: mass_scaling_dt values [s] (default
# "7.5e-4 1e-3"). --duration: simulated seconds (default the scenario's 7 s).
# Each case folds on its own (--no-fold-cache: the scaled net folds with its own mass).
# One worker thread (bit-identical to any thread count). Needs python3.
# HOOPSIM_BIN=path skips the build.
set -euo pipefail
cd "$(dirname "$0")/.."
modulus=12.0e6; targets="7.5e-4 1e-3"; duration=""
while [ $# -gt 0 ]; do
  case "$1" in
    --modulus) modulus="$2"; shift 2 ;;
    --targets) targets="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    *) echo "mass-scaling-locks.sh: unknown argument $1 (allowed: --modulus, --targets, --duration)" >&2; exit 2 ;;
  esac
done
export CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-1}
bin=${HOOPSIM_BIN:-}
if [ -z "$bin" ]; then cargo build --release --quiet --bin hoopsim; bin=target/release/hoopsim; fi
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
base=(--set "material[0].youngs_modulus=$modulus" --set simulation.threads=1)
[ -n "$duration" ] && base+=(--set "simulation.duration=$duration")
for t in none $targets; do
  extra=()
  [ "$t" != none ] && extra=(--set "simulation.mass_scaling_dt=$t")
  "$bin" check scenarios/jiang2020.toml "${base[@]}" "${extra[@]}" > "$work/$t.check" 2>&1
  "$bin" run scenarios/jiang2020.toml "${base[@]}" "${extra[@]}" --no-record --no-fold-cache \
    --json > "$work/$t.json" 2> "$work/$t.err" || true
done
python3 - "$work" "$modulus" none $targets <<'PY'
import json, re, sys
work, modulus, cases = sys.argv[1], sys.argv[2], sys.argv[3:]
print(f"jiang2020, cord modulus {modulus} Pa, whole deployment, one thread\n")
rows = []
for t in cases:
    j = json.load(open(f"{work}/{t}.json"))
    chk = open(f"{work}/{t}.check").read()
    err = open(f"{work}/{t}.err").read()
    m = re.search(r"dt = ([0-9.e+-]+) s \((\d+) steps\)", err)
    dt, steps = float(m.group(1)), int(m.group(2))
    m = re.search(r"wall time\s+([0-9.]+) s \(fold ([0-9.]+) s, deployment ([0-9.]+) s\)", err)
    fold, dep = float(m.group(2)), float(m.group(3))
    added = re.findall(r"mass scaling\s+group (\S+): rhoA x (\S+) \(own bound \S+ s\), added (\S+) kg", chk)
    by = re.search(r"stable dt bound\s+\S+ s \(omega_max \S+ rad/s, set by (.*)\)$", chk, re.M).group(1)
    rows.append(dict(t=t, dt=dt, by=by, steps=steps, fold=fold, dep=dep, added=added, j=j))
groups = [g["name"] for g in rows[0]["j"]["groups"]]
base = rows[0]
head = ["target", "dt [s] (set by)", "substeps", "fold / deploy wall [s]", "added mass [kg] (rhoA factor)",
        "completion", "deployment time [s]", "max lock-time change [s]", "same lock order"]
head += [f"peak {g} [N]" for g in groups] + ["energy residual / scale", "front RMS best fit [m]"]
print("| " + " | ".join(head) + " |")
print("| " + " | ".join("---" for _ in head) + " |")
for r in rows:
    j, b = r["j"], base["j"]
    add = ", ".join(f"{g} {float(a):.2f} (x{float(f):.2f})" for g, f, a in r["added"]) or "-"
    lt, blt = j["lock_times_s"], b["lock_times_s"]
    pairs = [(x, y) for x, y in zip(lt, blt) if x is not None and y is not None]
    dl = max((abs(x - y) for x, y in pairs), default=None)
    dlock = "-" if r is base else (f"{dl:.3f}" if dl is not None else "n/a")
    same = "-" if r is base else ("yes" if j["lock_order"] == b["lock_order"] else "no")
    dep_t = j.get("deployment_time_s")
    dep_s = f"{dep_t:.3f}" if dep_t is not None else "-"
    peaks = {g["name"]: g["peak_tension_n"] for g in j["groups"]}
    bpeaks = {g["name"]: g["peak_tension_n"] for g in b["groups"]}
    pk = [f"{peaks[g]:.2f}" + ("" if r is base else f" ({100 * (peaks[g] / bpeaks[g] - 1):+.1f}%)") for g in groups]
    surf = (j.get("surface") or {}).get("rms_best_fit_m")
    cells = [f"{r['t']}", f"{r['dt']:.3e} ({r['by']})", f"{r['steps']}", f"{r['fold']:.1f} / {r['dep']:.1f}", add,
             f"{j['completion']}", dep_s, dlock, same] + pk + [f"{j['energy_residual_relative']:+.2e}",
             f"{surf:.4f}" if surf is not None else "-"]
    print("| " + " | ".join(cells) + " |")
print()
for r in rows:
    lt = ", ".join("-" if x is None else f"{x:.3f}" for x in r["j"]["lock_times_s"])
    print(f"lock times {r['t']}: {lt}; order {r['j']['lock_order']}")
PY
