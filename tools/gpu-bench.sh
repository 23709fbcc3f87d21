#!/usr/bin/env bash
# GPU benchmark in one call (issue 10 items 4 and 5), for a session that has a GPU:
#   tools/gpu-bench.sh [--small] [--skip-tests] [--long [SUBSTEPS]]
#
# 1. builds the release binary and the two benchmark examples;
# 2. runs the GPU test binary with REQUIRE_GPU=1 (a missing adapter fails, never skips);
# 3. `hoopsim bench --backend gpu` at 1650 / 26 400 / 422 400 elements (each beside the
#    CPU in f32 on all cores), and the CPU's 1- against 2-thread f64 figures;
# 4. the large antenna: jiang2020 with net.subdivision 70 (207 517 net elements) and a
#    short fold (theta0 raised to 1.45 rad, so the fold, which always runs on the CPU,
#    takes 0.12 s), folded once, then the same fixed simulated span of the deployment on
#    the GPU and on the CPU in f32 from that folded state; prints both wall times and
#    throughputs and the GPU-CPU state difference against the stated bound (state_diff);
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
    SIZES=1650,26400; SUBDIV=12; SPAN=0.002; SECONDS_PER=0.5
else
    SIZES=1650,26400,422400; SUBDIV=70; SPAN=0.01; SECONDS_PER=1
fi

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

echo "== large antenna (jiang2020, subdivision $SUBDIV, span $SPAN s)"
SCEN="$OUT/antenna-large.toml"
sed -e "s/^subdivision = .*/subdivision = $SUBDIV/" \
    -e "s/^theta0 = .*/theta0 = 1.45/" \
    -e "s/^settle = .*/settle = 0.05/" \
    -e "s/^\[simulation\]/[simulation]\nprecision = \"f32\"/" \
    scenarios/jiang2020.toml > "$SCEN"
"$BIN" check "$SCEN" --until "$SPAN" > "$OUT/antenna-check.txt"
grep -iE "elements|step|memory|wall" "$OUT/antenna-check.txt" | head -n 12 || true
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
    esac
done < "$OUT/bench-gpu.txt"
while read -r line; do
    case "$line" in
        [0-9]*) printf '%-34s %s\n' "bench cpu" "$line" ;;
    esac
done < "$OUT/bench-cpu.txt"
printf '%-34s %s\n' "antenna fold (CPU)" "${FOLD_S} s"
printf '%-34s %s, %s\n' "antenna GPU, $SPAN s" "$(rate "$OUT/antenna-gpu.txt")" "$(wall "$OUT/antenna-gpu.txt")"
printf '%-34s %s, %s\n' "antenna CPU f32, $SPAN s" "$(rate "$OUT/antenna-cpu.txt")" "$(wall "$OUT/antenna-cpu.txt")"
printf '%-34s %s (%s)\n' "antenna GPU vs CPU f32" "$PARITY" "$DIFF"
printf '%-34s %s\n' "long horizon" "$LONG_RESULT"
[ "$PARITY" = "within bound" ] && [[ "$TEST_RESULT" != FAILED* ]] && [[ "$LONG_RESULT" != FAILED* ]]
