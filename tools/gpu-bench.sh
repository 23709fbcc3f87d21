#!/usr/bin/env bash
# GPU benchmark in one call (issue 10 items 4 and 5), for a session that has a GPU:
#   tools/gpu-bench.sh [--small] [--skip-tests] [--long [SUBSTEPS]]
#
# 1. builds the release binary and the two benchmark examples;
# 2. runs the GPU test binary with REQUIRE_GPU=1 (a missing adapter fails, never skips);
# 3. `hoopsim bench --backend gpu` at 1650 / 26 400 / 422 400 elements (each beside the
#    CPU in f32 on all cores; both GPU integration paths side by side where the
#    persistent single-workgroup path applies, and the fixed cost of a substep on each),
#    and the CPU's 1- against 2-thread f64 figures;
# 4. the large antenna: scenarios/astromesh12m.toml (the real-antenna scenario) with
#    net.subdivision 50 (about 212 000 elements) and precision f32. Its rim ties are
#    short (the nets meet at the rim), so the stable step is ~1.5e-9 s there: the fold
#    (always on the CPU) is shortened to 2.3e-6 rad (theta0 = 1.570794, just below the
#    lock angle pi/2; no settling) and the span is a fixed number of substeps
#    (ANTENNA_STEPS, default 200). Folded once; then the same span of the deployment
#    schedule on the GPU and on the CPU in f32 from that folded state; prints both wall
#    times and throughputs and the GPU-CPU state difference against the stated bound;
# 5. with --long: examples/long_horizon, f32 two-float positions against f64 over
#    SUBSTEPS (default 1e8) substeps, drift per simulated second.
# Prints one table at the end; everything also lands in $OUT (default target/gpu-bench).
#
# --small: 1650 and 26 400 elements only and subdivision 12 (5 833 elements) for the
# antenna: a smoke run that finishes on lavapipe (software Vulkan) on a 2-core machine.
# Budget on an H100 (estimated from the counted bytes, README "GPU backend"): well under
# 10 minutes without --long; --long at 1e8 substeps is bounded by the per-substep fixed
# cost (about 1e8 x 10 us, some 20 minutes) and prints its checkpoints as it goes.
set -euo pipefail
cd "$(dirname "$0")/.."

SMALL=0
TESTS=1
LONG=""
while [ $# -gt 0 ]; do
    case "$1" in
        --small) SMALL=1 ;;
        --skip-tests) TESTS=0 ;;
        --long)
            LONG=1e8
            if [ $# -gt 1 ] && [[ "$2" =~ ^[0-9eE.+]+$ ]]; then LONG="$2"; shift; fi
            ;;
        *) echo "gpu-bench.sh: unknown option $1 (allowed: --small, --skip-tests, --long [SUBSTEPS])" >&2; exit 2 ;;
    esac
    shift
done

OUT=${OUT:-target/gpu-bench}
mkdir -p "$OUT"
BIN=target/release/hoopsim
if [ "$SMALL" = 1 ]; then
    SIZES=1650,26400; SUBDIV=8; SECONDS_PER=0.5
else
    SIZES=1650,26400,422400; SUBDIV=50; SECONDS_PER=1
fi
ANTENNA_STEPS=${ANTENNA_STEPS:-200}

echo "== build"
cargo build --release --bin hoopsim --example long_horizon --example state_diff 2>&1 | tail -n 2
"$BIN" info | tee "$OUT/info.txt"

TEST_RESULT="skipped"
if [ "$TESTS" = 1 ]; then
    echo "== GPU tests (REQUIRE_GPU=1)"
    if REQUIRE_GPU=1 cargo test --release --test gpu > "$OUT/tests.log" 2>&1; then
        TEST_RESULT="passed"
    else
        TEST_RESULT="FAILED (see $OUT/tests.log)"
    fi
    grep -E "^test result" "$OUT/tests.log" || true
fi

echo "== GPU bench ($SIZES elements)"
"$BIN" bench --backend gpu --bending on --elements "$SIZES" --repeat 3 --seconds "$SECONDS_PER" \
    | tee "$OUT/bench-gpu.txt"
echo "== CPU threads (f64, bending, consistent mass)"
"$BIN" bench --elements 1024,2048,16384 --threads 1,2 --precision f64 --bending on --repeat 5 \
    --seconds 0.3 | tee "$OUT/bench-cpu.txt"

SCEN="$OUT/antenna-large.toml"
sed -e "s/^subdivision = .*/subdivision = $SUBDIV/" \
    -e "s/^theta0 = .*/theta0 = 1.570794/" \
    -e "s/^settle = .*/settle = 0.0/" \
    -e "s/^duration = .*/duration = 1.0/" \
    -e "s/^\[simulation\]/[simulation]\nprecision = \"f32\"/" \
    scenarios/astromesh12m.toml > "$SCEN"
"$BIN" check "$SCEN" > "$OUT/antenna-check.txt"
DT=$(awk '/^chosen dt/ {print $3}' "$OUT/antenna-check.txt")
SPAN=$(printf "%.6e" "$(echo "$ANTENNA_STEPS * $DT" | sed "s/e/*10^/" | bc -l)")
ELEMS=$(awk '/^elements/ {print $2; exit}' "$OUT/antenna-check.txt")
echo "== large antenna (astromesh12m, subdivision $SUBDIV: $ELEMS elements, dt $DT s, $ANTENNA_STEPS substeps = $SPAN s)"
t0=$(date +%s.%N)
"$BIN" fold "$SCEN" --out "$OUT/fold.state" > /dev/null
t1=$(date +%s.%N)
FOLD_S=$(echo "$t1 - $t0" | bc)
for b in gpu cpu; do
    "$BIN" run "$SCEN" --backend "$b" --resume "$OUT/fold.state" --until "$SPAN" --no-record \
        --checkpoint "$OUT/$b.state" > "$OUT/antenna-$b.txt" 2>&1
done
DIFF=$(cargo run --release -q --example state_diff -- "$OUT/gpu.state" "$OUT/cpu.state" \
    "$OUT/fold.state" 1e-3 2>&1) && PARITY="within bound" || PARITY="OUTSIDE BOUND"
echo "$DIFF"
rate() { grep -oiE "[0-9.]+e[+-]?[0-9]+ element-steps/s" "$1" | head -n 1 || echo "?"; }
wall() { grep -oiE "wall[^0-9]*[0-9.]+ ?s" "$1" | head -n 1 || echo "?"; }

LONG_RESULT="not run (--long)"
if [ -n "$LONG" ]; then
    echo "== long horizon ($LONG substeps)"
    if cargo run --release -q --example long_horizon -- --backend gpu --steps "$LONG" \
        | tee "$OUT/long-horizon.txt"; then
        LONG_RESULT=$(tail -n 1 "$OUT/long-horizon.txt")
    else
        LONG_RESULT="FAILED: $(tail -n 1 "$OUT/long-horizon.txt")"
    fi
fi

echo
echo "================ gpu-bench summary ($(grep -m1 -iE "adapter|name" "$OUT/info.txt" | head -c 100))"
printf '%-34s %s\n' "GPU tests (REQUIRE_GPU=1)" "$TEST_RESULT"
while read -r line; do
    case "$line" in
        [0-9]*) printf '%-34s %s\n' "bench gpu" "$line" ;;
        "fixed cost"*) printf '%-34s %s\n' "bench gpu" "$line" ;;
    esac
done < "$OUT/bench-gpu.txt"
# Persistent against multi-dispatch path, same size and bending, measured in the same run.
awk '$3 == "dispatch" { d[$1 " " $2] = $5 } $3 == "persist" { p[$1 " " $2] = $5 }
     END { for (k in p) if (k in d) printf "%-34s %s elements (bending %s): %.2fx the multi-dispatch rate\n",
           "persistent vs dispatch path", substr(k, 1, index(k, " ") - 1), substr(k, index(k, " ") + 1), p[k] / d[k] }' \
    "$OUT/bench-gpu.txt"
while read -r line; do
    case "$line" in
        [0-9]*) printf '%-34s %s\n' "bench cpu" "$line" ;;
    esac
done < "$OUT/bench-cpu.txt"
printf '%-34s %s\n' "antenna fold (CPU)" "${FOLD_S} s"
printf '%-34s %s, %s\n' "antenna GPU, $ANTENNA_STEPS substeps" "$(rate "$OUT/antenna-gpu.txt")" "$(wall "$OUT/antenna-gpu.txt")"
printf '%-34s %s, %s\n' "antenna CPU f32, $ANTENNA_STEPS substeps" "$(rate "$OUT/antenna-cpu.txt")" "$(wall "$OUT/antenna-cpu.txt")"
printf '%-34s %s (%s)\n' "antenna GPU vs CPU f32" "$PARITY" "$DIFF"
printf '%-34s %s\n' "long horizon" "$LONG_RESULT"
[ "$PARITY" = "within bound" ] && [[ "$TEST_RESULT" != FAILED* ]] && [[ "$LONG_RESULT" != FAILED* ]]
