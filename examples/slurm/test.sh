#!/usr/bin/env bash
# End-to-end test of examples/slurm on a real Slurm: starts a single-node cluster on this
# machine (munged, slurmctld, slurmd, everything under a temporary folder), submits a small
# campaign as a 4-task job array with submit.sh, waits for the shards and the dependent
# merge, and checks that the merged result folder is byte-identical (diff -r, nothing
# excluded) to `uam campaign` of the same file on one machine.
#
#   examples/slurm/test.sh            (as root; uses target/release/uam, or $UAM)
#
# Installs Debian's slurm-wlm and munge with apt-get when they are absent. Stops every
# daemon it started on exit. Exits non-zero on any failure. Takes about a minute.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
UAM=${UAM:-$root/target/release/uam}
export UAM

fail() {
    echo "slurm test: FAILED: $*" >&2
    exit 1
}
say() { echo "slurm test: $*"; }

[ -x "$UAM" ] || fail "no uam binary at $UAM (cargo build --release, or set UAM)"
[ "$(id -u)" -eq 0 ] || fail "must run as root (it starts slurmctld, slurmd and munged)"

# --- packages -------------------------------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null ||
    ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q slurm-wlm munge >/dev/null
fi

# --- a private cluster under a temporary folder --------------------------------------
tmp=$(mktemp -d /tmp/uam-slurm-test.XXXXXX)
chmod 700 "$tmp"
pids=()
cleanup() {
    local rc=$?
    for p in "${pids[@]}"; do
        kill "$p" 2>/dev/null || true
    done
    for p in "${pids[@]}"; do
        # Up to 10 s for each daemon to stop, then kill it.
        for _ in $(seq 100); do
            kill -0 "$p" 2>/dev/null || break
            sleep 0.1
        done
        kill -9 "$p" 2>/dev/null || true
    done
    if [ "$rc" -ne 0 ]; then
        for log in "$tmp"/log/*.log "$tmp"/out/logs/*; do
            [ -f "$log" ] || continue
            echo "--- $log (last 20 lines)" >&2
            tail -n 20 "$log" >&2
        done
    fi
    rm -rf "$tmp"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

mkdir -p "$tmp"/munge "$tmp"/log "$tmp"/state "$tmp"/spool "$tmp"/run
chmod 700 "$tmp"/munge

# munged with a fresh key, on its own socket.
key=$tmp/munge/munge.key
mungekey --create --keyfile="$key" 2>/dev/null ||
    dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
chmod 400 "$key"
socket=$tmp/munge/munge.socket
munged --foreground --force --socket="$socket" --key-file="$key" \
    --pid-file="$tmp/run/munged.pid" --log-file="$tmp/log/munged.log" \
    --seed-file="$tmp/munge/munged.seed" 2>>"$tmp/log/munged.log" &
pids+=($!)
for _ in $(seq 50); do
    [ -S "$socket" ] && break
    sleep 0.1
done
[ -S "$socket" ] || fail "munged did not start"
munge --socket="$socket" -n | unmunge --socket="$socket" >/dev/null ||
    fail "munge cannot encode and decode a credential"

# Two free TCP ports for slurmctld and slurmd (another cluster may use the usual ones).
free_port() {
    python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
ctld_port=$(free_port)
slurmd_port=$(free_port)
[ "$ctld_port" != "$slurmd_port" ] || slurmd_port=$((ctld_port + 1))

node=$(hostname -s)
cpus=$(nproc)
export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=uamtest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/run/slurmctld.pid
SlurmdPidFile=$tmp/run/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MinJobAge=600
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D -i -f "$SLURM_CONF" >>"$tmp/log/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$node" >>"$tmp/log/slurmd.log" 2>&1 &
pids+=($!)

# Wait (at most 60 s) for the node to be idle.
state=
for _ in $(seq 120); do
    state=$(sinfo -h -n "$node" -o %t 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 0.5
done
[ "$state" = idle ] || fail "node $node not idle after 60 s (state '${state:-none}')"
say "single-node cluster up: node $node, $cpus CPUs, slurmctld on port $ctld_port"

# --- a small campaign ----------------------------------------------------------------
work=$tmp/work
mkdir -p "$work"
cat >"$work/base.toml" <<'EOF'
name = "slurm-base"
description = "[P]'s trajectory for 3 s with a payload, gusts and sensor noise."
duration = 3.0
[timing]
control_period = 0.01
integrator = { kind = "rk4", step = 0.001 }
[reference]
kind = "paper"
[[events]]
kind = "payload"
time = 1.5
mass = 0.025
[effects]
seed = 1
wind = [{ kind = "gust", sigma = [0.3, 0.3, 0.15], correlation_time = 1.0 }]
[effects.noise]
xi_std = [0.005, 0.005, 0.005, 0.00175, 0.00175, 0.00175, 0.00175, 0.00175]
[effects.mismatch]
base_mass = 1.0
[metrics]
windows = []
[[controllers]]
name = "NTSTW"
law = "ntstw"
[[controllers]]
name = "PD"
law = "pd"
EOF
cat >"$work/campaign.toml" <<'EOF'
name = "slurm-small"
description = "Payload and base mass on a 3 s run, cut into 4 shards."
base = "base.toml"
runs = 10
seed = 11
steady_from = 1.0
payload_window = 1.0

[[vary]]
target = "events[0].mass"
dist = { kind = "uniform", low = 0.0, high = 0.1 }

[[vary]]
target = "events[0].time"
dist = { kind = "uniform", low = 0.5, high = 2.5 }

[[vary]]
target = "effects.mismatch.base_mass"
dist = { kind = "uniform", low = 0.8, high = 1.2 }
EOF

# --- submit: 4 shards, then the merge -------------------------------------------------
cd "$work"
ids=$("$here/submit.sh" campaign.toml 4 "$tmp/out" --cpus-per-task=1 --partition=test)
read -r array merge <<<"$ids"
[ -n "${array:-}" ] && [ -n "${merge:-}" ] || fail "submit.sh printed '$ids', not two job ids"
say "submitted job array $array and merge job $merge"

# Wait (at most 120 s) for the merge job to leave the queue.
left=
for _ in $(seq 240); do
    left=$(squeue -h -j "$array,$merge" -o %i 2>/dev/null || true)
    [ -z "$left" ] && break
    sleep 0.5
done
[ -z "$left" ] || fail "jobs still queued or running after 120 s: $(echo $left)"

# Every task of the array and the merge completed (job records are kept for MinJobAge).
job_state() { scontrol show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p'; }
for t in 1 2 3 4; do
    s=$(job_state "${array}_$t")
    [ "$s" = COMPLETED ] || fail "array task ${array}_$t ended $s"
done
s=$(job_state "$merge")
[ "$s" = COMPLETED ] || fail "merge job $merge ended $s"
say "4 shards and the merge completed"

# --- the same campaign on one machine, and the comparison ------------------------------
"$UAM" campaign campaign.toml --out "$tmp/single" --quiet >/dev/null
[ -d "$tmp/out/slurm-small" ] || fail "no merged folder $tmp/out/slurm-small"
diff -r "$tmp/single/slurm-small" "$tmp/out/slurm-small" >&2 ||
    fail "the merged folder differs from the single-machine run"
n_files=$(find "$tmp/out/slurm-small" -type f | wc -l)
say "OK: the merged folder of the 4 shards equals the single-machine run ($n_files files, byte for byte)"
