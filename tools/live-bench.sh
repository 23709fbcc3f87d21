#!/usr/bin/env bash
# What the live view (`hoopsim run --live`) costs the run: the same scenario run ROUNDS
# times in interleaved rounds, each round with
#   off       --no-record
#   record    the MCAP recording alone
#   live      recording + --live, nobody connected
#   reader    recording + --live, a client subscribed to every topic and reading
#   stalled   recording + --live, a client subscribed to every topic that never reads
# and prints the run loop's wall time of each (the summary's wall time less the fold, which
# comes from the fold cache), the best per case and its ratio to `record`, and what the
# reading client received. The client is examples/live_client.rs.
#
# Usage: tools/live-bench.sh [SCENARIO] (default scenarios/jiang2020.toml)
#        ROUNDS=3 UNTIL=SECONDS tools/live-bench.sh ...
# Needs: cargo build --release && cargo build --release --example live_client
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/hoopsim}
CLIENT=${CLIENT:-target/release/examples/live_client}
SCENARIO=${1:-scenarios/jiang2020.toml}
ROUNDS=${ROUNDS:-3}
UNTIL=${UNTIL:+--until $UNTIL}
dir=$(mktemp -d)
client_pid=
cleanup() {
    [ -n "$client_pid" ] && kill "$client_pid" 2>/dev/null || true
    rm -rf "$dir"
}
trap cleanup EXIT

echo "scenario $SCENARIO, $ROUNDS rounds; load: $(uptime | sed 's/.*load/load/')"
# Fold once (the cache in out/ is reused by every run below).
"$BIN" run "$SCENARIO" $UNTIL --no-record >/dev/null 2>&1

# The loop's wall time from the summary: "wall time  X s (fold F s, deployment D s)" or "X s".
loop_wall() {
    sed -n 's/^wall time *//p' "$1" | sed -E 's/.*deployment ([0-9.]+) s.*/\1/; s/^([0-9.]+) s$/\1/'
}

# run_case NAME [client mode]: one run; prints its loop wall time.
run_case() {
    local name=$1 mode=${2:-}
    local args=(run "$SCENARIO" $UNTIL)
    case $name in
    off) args+=(--no-record) ;;
    record) args+=(--out "$dir/$name.mcap") ;;
    *) args+=(--out "$dir/$name.mcap" --live 127.0.0.1:0) ;;
    esac
    "$BIN" "${args[@]}" >"$dir/summary" 2>"$dir/stderr" &
    local run_pid=$!
    client_pid=
    if [ -n "$mode" ]; then
        local addr=
        while [ -z "$addr" ]; do
            kill -0 "$run_pid" 2>/dev/null || { cat "$dir/stderr"; exit 1; }
            addr=$(sed -n 's/^hoopsim: live view on ws:\/\/\([^ ]*\).*/\1/p' "$dir/stderr")
            sleep 0.05
        done
        if [ "$mode" = stall ]; then
            "$CLIENT" "$addr" --stall >"$dir/client" 2>&1 &
        else
            "$CLIENT" "$addr" >"$dir/client" 2>&1 &
        fi
        client_pid=$!
    fi
    wait "$run_pid"
    if [ -n "$client_pid" ]; then
        if [ "$mode" = stall ]; then kill "$client_pid" 2>/dev/null || true; fi
        wait "$client_pid" 2>/dev/null || true
        client_pid=
        [ "$mode" = read ] && sed -n 's/^live_client: //p' "$dir/client" >"$dir/received"
    fi
    loop_wall "$dir/summary"
}

declare -A best
cases=(off record live reader stalled)
for r in $(seq "$ROUNDS"); do
    line="round $r:"
    for c in "${cases[@]}"; do
        case $c in
        reader) w=$(run_case "$c" read) ;;
        stalled) w=$(run_case "$c" stall) ;;
        *) w=$(run_case "$c") ;;
        esac
        line+=" $c $w s"
        if [ -z "${best[$c]:-}" ] || awk "BEGIN{exit !($w < ${best[$c]})}"; then best[$c]=$w; fi
    done
    echo "$line"
done
for c in "${cases[@]}"; do
    awk -v c="$c" -v w="${best[$c]}" -v r="${best[record]}" \
        'BEGIN{printf "best %-8s %8.3f s  ratio to record %.3f\n", c, w, w / r}'
done
echo "reading client received (last round): $(cat "$dir/received" 2>/dev/null)"
cmp -s <(head -c 100000 "$dir/record.mcap") <(head -c 100000 "$dir/live.mcap") &&
    echo "first 100 kB of the record and live recordings identical" ||
    echo "the record and live recordings differ in their first 100 kB"
echo "sizes: record $(stat -c %s "$dir/record.mcap"), live $(stat -c %s "$dir/live.mcap"), reader $(stat -c %s "$dir/reader.mcap"), stalled $(stat -c %s "$dir/stalled.mcap") bytes"
