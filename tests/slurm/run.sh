#!/usr/bin/env bash
# `hoopsim sweep --slurm` against a real single-node Slurm (README "Sweeps on Slurm").
#
#   tests/slurm/run.sh HOOPSIM_BINARY SCENARIO_DIR
#
# Starts its own munged, slurmctld and slurmd on localhost (private key, sockets, ports,
# state and spool directories under one temporary directory; nothing in /etc is used or
# changed), then:
#   1. runs a small sweep locally (the reference table);
#   2. submits it with `hoopsim sweep --slurm --submit --tasks 2` (an sbatch --array of two
#      shards and a merge job with --dependency=afterok), and cancels the array while its
#      tasks are running: each task must end cleanly on Slurm's SIGTERM (its log says
#      "interrupted", some variants finished, not all) and the merge job must not run;
#   3. submits the same command again: the tasks resume (their logs count the variants
#      already done), the merge job runs, and its table must equal the local one byte for
#      byte.
# Tears everything down on every exit path. Exit 0: passed; 77: Slurm cannot start here
# (not root, a tool missing, a daemon that does not come up; the reason is printed);
# anything else: failed. Runs in ~30-60 s.
set -uo pipefail

HOOPSIM=${1:?usage: run.sh HOOPSIM_BINARY SCENARIO_DIR}
SCENARIOS=${2:?usage: run.sh HOOPSIM_BINARY SCENARIO_DIR}
HOOPSIM=$(readlink -f "$HOOPSIM")
SCENARIOS=$(readlink -f "$SCENARIOS")

skip() { echo "SKIP (Slurm cannot start here): $*"; exit 77; }
fail() { echo "FAIL: $*"; show_logs; exit 1; }
log() { echo "[slurm-test $(date +%T)] $*"; }

[ "$(id -u)" = 0 ] || skip "needs root to run slurmd and submit as the SlurmUser"
for t in munged slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
  command -v "$t" >/dev/null || skip "$t not installed (apt-get install slurm-wlm munge)"
done

D=$(mktemp -d /tmp/hoopsim-slurm.XXXXXX)
chmod 700 "$D"
PIDS=()
show_logs() {
  for f in "$D"/munged.log "$D"/slurmctld.log "$D"/slurmd.log "$D"/out/slurm/*.log; do
    [ -f "$f" ] && { echo "--- $f (last 15 lines)"; tail -n 15 "$f"; }
  done
}
teardown() {
  if [ -n "${SLURM_CONF:-}" ]; then
    scancel --quiet --user=root >/dev/null 2>&1 || true
  fi
  # Only the daemons this script started, by their process ids, last started first.
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
    kill "${PIDS[i]}" 2>/dev/null || true
  done
  for p in "${PIDS[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  rm -rf "$D"
}
trap teardown EXIT

# munge: a fresh key and a private socket.
dd if=/dev/urandom of="$D/munge.key" bs=1024 count=1 status=none
chmod 400 "$D/munge.key"
munged --foreground --force --key-file="$D/munge.key" --socket="$D/munge.socket" \
  --pid-file="$D/munged.pid" --log-file="$D/munged.log" --seed-file="$D/munged.seed" \
  >"$D/munged.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 50); do [ -S "$D/munge.socket" ] && break; sleep 0.1; done
[ -S "$D/munge.socket" ] || { cat "$D/munged.out"; skip "munged did not start"; }

# Two free TCP ports for slurmctld and slurmd.
free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'
}
P1=$(free_port); P2=$(free_port)
[ "$P1" != "$P2" ] || P2=$((P1 + 1))
NODE=$(hostname -s)
CPUS=$(nproc)
mkdir -p "$D/state" "$D/spool"
export SLURM_CONF="$D/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=hoopsimtest
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$P1
SlurmdPort=$P2
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$D/munge.socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmctldLogFile=$D/slurmctld.log
SlurmdLogFile=$D/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
ReturnToService=2
KillWait=20
MinJobAge=600
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$CPUS State=UNKNOWN
PartitionName=test Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -i -f "$SLURM_CONF" >"$D/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D -f "$SLURM_CONF" -N "$NODE" >"$D/slurmd.out" 2>&1 &
PIDS+=($!)
up=""
for _ in $(seq 100); do
  st=$(sinfo -h -N -o %t 2>/dev/null | head -n 1)
  case "$st" in idle*|mix*|alloc*) up=1; break ;; esac
  sleep 0.3
done
[ -n "$up" ] || { cat "$D"/slurmctld.out "$D"/slurmd.out; show_logs; skip "slurmctld/slurmd did not bring node $NODE up (state '${st:-none}')"; }
log "Slurm $(sinfo -V) up: node $NODE, $CPUS CPUs, ports $P1/$P2"

# The sweep: 6 variants of a coarse jiang2020 (m = 2, 6 s simulated at dt = 1e-4 s: ~1 s
# each, so the cancel lands mid-way). At the coarse net's own stable step a variant took
# 0.1 s and all six could finish between the first result and the cancel (seen in CI).
cat >"$D/s.toml" <<EOF
base = "$SCENARIOS/jiang2020.toml"
samples = 3
seed = 11
[set]
net.subdivision = 2
simulation.duration = 6.0
simulation.dt = 1.0e-4
[[grid]]
key = "drive.motor.force"
values = [5.0, 8.0]
[[random]]
key = "drive.friction_scatter"
dist = "lognormal"
mean = 0.0
std = 0.3
per = 11
EOF
N=6

"$HOOPSIM" sweep "$D/s.toml" --workers 2 --no-figures --out "$D/local" >"$D/local.out" 2>&1 \
  || { cat "$D/local.out"; fail "the local sweep failed"; }
log "local sweep: $(tail -n 1 "$D/local.out")"

job_ids() { sed -n 's/^submitted array job \([0-9]*\); merge job \([0-9]*\).*/\1 \2/p' "$1"; }
in_queue() { [ -n "$(squeue -h -j "$1" -o %i 2>/dev/null)" ]; }
job_state() { scontrol show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n 1; }
finished() { ls "$D/out/variants" 2>/dev/null | grep -c '\.json$'; }

# First submission, cancelled while the tasks run.
"$HOOPSIM" sweep "$D/s.toml" --slurm --submit --tasks 2 --out "$D/out" >"$D/submit1.out" 2>&1 \
  || { cat "$D/submit1.out"; fail "sweep --slurm --submit failed"; }
read -r A1 M1 <<<"$(job_ids "$D/submit1.out")"
[ -n "${M1:-}" ] || { cat "$D/submit1.out"; fail "no job ids in the submit output"; }
grep -q -- "--array=0-1" "$D/out/slurm/array.sbatch" || fail "array.sbatch has no --array=0-1"
log "submitted array $A1, merge $M1 (afterok)"
for _ in $(seq 600); do
  [ "$(finished)" -ge 1 ] && break
  sleep 0.1
done
k=$(finished)
[ "$k" -ge 1 ] && [ "$k" -lt $N ] || fail "expected to cancel mid-way, found $k of $N results"
scancel "$A1"
for _ in $(seq 300); do in_queue "$A1" || break; sleep 0.2; done
in_queue "$A1" && fail "array $A1 still queued 60 s after scancel"
for _ in $(seq 50); do in_queue "$M1" || break; sleep 0.2; done
[ -f "$D/out/outcomes.csv" ] && fail "the merge job ran although the array was cancelled"
k=$(finished)
log "cancelled: $k of $N variants finished; merge job $M1: $(job_state "$M1")"
[ "$k" -lt $N ] || fail "every variant had finished before the cancel took effect: nothing to resume"
grep -l "interrupted: rerun" "$D"/out/slurm/task_*.log >/dev/null \
  || fail "no task log says it was interrupted (SIGTERM not handled cleanly?)"
ls "$D/out/variants" | grep -v '\.json$' && fail "partial result files left behind"
for f in "$D"/out/slurm/task_*.log; do cp "$f" "$f.first"; done

# Resubmission: the tasks skip the finished variants, the merge job writes the table.
"$HOOPSIM" sweep "$D/s.toml" --slurm --submit --tasks 2 --out "$D/out" >"$D/submit2.out" 2>&1 \
  || { cat "$D/submit2.out"; fail "the resubmission failed"; }
read -r A2 M2 <<<"$(job_ids "$D/submit2.out")"
log "resubmitted: array $A2, merge $M2"
for _ in $(seq 600); do in_queue "$A2" || in_queue "$M2" || break; sleep 0.2; done
in_queue "$M2" && fail "merge job $M2 still queued after 120 s"
st=$(job_state "$M2")
[ "$st" = COMPLETED ] || fail "merge job $M2 ended $st"
done_before=$(cat "$D"/out/slurm/task_*.log | sed -n 's/.* \([0-9]*\) already done.*/\1/p' | awk '{s += $1} END {print s + 0}')
[ "$done_before" = "$k" ] || fail "the resumed tasks skipped $done_before variants, $k had finished"
cmp "$D/local/outcomes.csv" "$D/out/outcomes.csv" || fail "merged table differs from the local one"
[ -f "$D/out/tornado.png" ] || fail "the merge job drew no figures"
log "PASS: resumed $done_before finished variants; merged table ($(($(wc -l <"$D/out/outcomes.csv") - 1)) rows) equals the local sweep's"
exit 0
