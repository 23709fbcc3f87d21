#!/usr/bin/env bash
# What the live view (`hoopsim run --live`) costs the run: the same scenario run ROUNDS
# times in interleaved rounds, each round with
#   off       --no-record
#   record    the MCAP recording alone
#   live      recording + --live, nobody connected
#   reader    recording + --live, a client subscribed to every topic and reading
#   stalled   recording + --live, a client subscribed to every topic that never reads
# and prints the run loop's wall time of each (the summary's wall time less the fold, which
# comes from the fold cache) and the process's CPU time (user + system, all threads: the
# solver, the MCAP writer, the server's runtime), the best per case and its ratio to
# `record`, what the reading client received, and whether the recordings of `record` and
# `live` are the same bytes up to the summary record (which holds the wall time). One
# solver thread (THREADS=1) so the runs do the same work whatever the load. The client is tools/live_client.py (Python standard library).
#
# Usage: tools/live-bench.sh [SCENARIO] (default scenarios/jiang2020.toml)
#        ROUNDS=3 UNTIL=SECONDS tools/live-bench.sh ...
# Needs: cargo build --release; python3
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/hoopsim}
CLIENT=${CLIENT:-tools/live_client.py}
SCENARIO=${1:-scenarios/jiang2020.toml}
ROUNDS=${ROUNDS:-3}
UNTIL=${UNTIL:+--until $UNTIL}
THREADS=${THREADS:-1}
dir=$(mktemp -d)
client_pid=
cleanup() {
    [ -n "$client_pid" ] && kill "$client_pid" 2>/dev/null || true
    rm -rf "$dir"
}
trap cleanup EXIT

echo "scenario $SCENARIO, $ROUNDS rounds; load: $(uptime | sed 's/.*load/load/')"
# Fold once (the cache in out/ is reused by every run below).
"$BIN" run "$SCENARIO" $UNTIL --threads "$THREADS" --no-record >/dev/null 2>&1

# The loop's wall time from the summary: "wall time  X s (fold F s, deployment D s)" or "X s".
loop_wall() {
    sed -n 's/^wall time *//p' "$1" | sed -E 's/.*deployment ([0-9.]+) s.*/\1/; s/^([0-9.]+) s$/\1/'
}

# run_case NAME [client mode]: one run; prints its loop wall time and CPU time.
run_case() {
    local name=$1 mode=${2:-}
    local args=(run "$SCENARIO" $UNTIL --threads "$THREADS")
    case $name in
    off) args+=(--no-record) ;;
    record) args+=(--out "$dir/$name.mcap") ;;
    *) args+=(--out "$dir/$name.mcap" --live 127.0.0.1:0) ;;
    esac
    /usr/bin/time -f "%U %S" -o "$dir/time" "$BIN" "${args[@]}" >"$dir/summary" 2>"$dir/stderr" &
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
    echo "$(loop_wall "$dir/summary") $(awk '{print $1 + $2}' "$dir/time")"
}

declare -A best cpu
cases=(off record live reader stalled)
for r in $(seq "$ROUNDS"); do
    line="round $r (wall/cpu s):"
    for c in "${cases[@]}"; do
        case $c in
        reader) out=$(run_case "$c" read) ;;
        stalled) out=$(run_case "$c" stall) ;;
        *) out=$(run_case "$c") ;;
        esac
        read -r w u <<<"$out"
        line+=" $c $w/$u"
        if [ -z "${best[$c]:-}" ] || awk "BEGIN{exit !($w < ${best[$c]})}"; then best[$c]=$w; fi
        if [ -z "${cpu[$c]:-}" ] || awk "BEGIN{exit !($u < ${cpu[$c]})}"; then cpu[$c]=$u; fi
    done
    echo "$line"
done
for c in "${cases[@]}"; do
    awk -v c="$c" -v w="${best[$c]}" -v r="${best[record]}" -v u="${cpu[$c]}" -v ur="${cpu[record]}" \
        'BEGIN{printf "best %-8s loop %8.3f s (x%.3f of record)  cpu %8.3f s (x%.3f)\n", c, w, w / r, u, u / ur}'
done
echo "reading client received (last round): $(cat "$dir/received" 2>/dev/null)"
# The records of both files up to the summary metadata record (opcode 0x0C named "summary").
python3 - "$dir/record.mcap" "$dir/live.mcap" <<'EOF'
import struct, sys
def before_summary(path):
    b = open(path, "rb").read()
    at = 8
    while at + 9 <= len(b):
        n = struct.unpack("<Q", b[at + 1:at + 9])[0]
        body = b[at + 9:at + 9 + n]
        if b[at] == 0x0C and body[4:4 + struct.unpack("<I", body[:4])[0]] == b"summary":
            return b[:at]
        at += 9 + n
    sys.exit(f"{path}: no summary record")
a, b = (before_summary(p) for p in sys.argv[1:])
print(f"record vs live up to the summary record: {'identical' if a == b else 'DIFFERENT'} ({len(a)} bytes)")
EOF
echo "sizes: record $(stat -c %s "$dir/record.mcap"), live $(stat -c %s "$dir/live.mcap"), reader $(stat -c %s "$dir/reader.mcap"), stalled $(stat -c %s "$dir/stalled.mcap") bytes"
