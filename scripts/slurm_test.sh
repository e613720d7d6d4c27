#!/usr/bin/env bash
# A study as a Slurm job array on a real (single-node) Slurm cluster, checked against a single run.
#
#   bash scripts/slurm_test.sh [TERRAWATT_BINARY]
#   PRESET=scale SEEDS=0..50 SIZE=500 TASKS=4 bash scripts/slurm_test.sh   # docs/scale.md's timing
#
# Needs root on a Debian/Ubuntu machine: installs Debian's slurm-wlm and munge if sbatch is
# missing, starts munged, slurmctld and slurmd on this machine with a throw-away configuration
# (in a temporary directory), has `terrawatt study --sbatch 4` print the submit script for a
# small preset, runs it (a 4-task array, then the merge that depends on it), waits, and checks
# that the merged episodes.csv and summary.md are byte-identical to one `terrawatt study` run of
# the same seeds. Then it reruns one shard by hand, as a requeued task would, to show that --resume
# skips a finished shard, and stops the daemons (also on failure). docs/scale.md describes it;
# .ci/run runs it when it runs as root with apt-get.
set -euo pipefail

cd "$(dirname "$0")/.."
bin="${1:-target/release/terrawatt}"
[ -x "$bin" ] || cargo build --release -q -p terrawatt-cli
bin="$(realpath "$bin")"

if ! command -v sbatch >/dev/null; then
    echo "== installing slurm-wlm and munge (apt)"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null
fi

work="$(mktemp -d /tmp/terrawatt-slurm.XXXXXX)"
host="$(hostname -s)"
conf="$work/slurm.conf"
mkdir -p "$work/state" "$work/spool" "$work/munge"
export SLURM_CONF="$conf"

cleanup() {
    scontrol shutdown >/dev/null 2>&1 || true
    sleep 1
    [ -f "$work/slurmd.pid" ] && kill "$(cat "$work/slurmd.pid")" 2>/dev/null || true
    [ -f "$work/slurmctld.pid" ] && kill "$(cat "$work/slurmctld.pid")" 2>/dev/null || true
    pkill -f "munged --pid-file=$work/munged.pid" 2>/dev/null || true
    pkill -f "munged --force --pid-file=$work/munged.pid" 2>/dev/null || true
}
trap cleanup EXIT

echo "== munge"
if [ ! -s /etc/munge/munge.key ]; then
    if command -v mungekey >/dev/null; then mungekey --create --force >/dev/null; else create-munge-key -f >/dev/null; fi
fi
chown munge:munge /etc/munge/munge.key 2>/dev/null || true
chmod 0400 /etc/munge/munge.key
mkdir -p /run/munge && chown munge:munge /run/munge 2>/dev/null || true
runuser -u munge -- /usr/sbin/munged --pid-file="$work/munged.pid" 2>/dev/null \
    || /usr/sbin/munged --force --pid-file="$work/munged.pid"
munge -n | unmunge >/dev/null

cpus="$(nproc)"
mem_mb="$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))"
cat >"$conf" <<EOF
ClusterName=terrawatt-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

echo "== slurmctld and slurmd on $host ($cpus CPUs)"
slurmctld -f "$conf"
slurmd -f "$conf"
for _ in $(seq 60); do
    sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)' && break
    sleep 1
done
sinfo

preset="${PRESET:-informative}" seeds="${SEEDS:-0..12}" size="${SIZE:-24}" tasks="${TASKS:-4}"
out="$work/array"
echo "== terrawatt study --sbatch $tasks ($preset, seeds $seeds, ${size}x${size})"
"$bin" study --preset "$preset" --seeds "$seeds" --size "$size" --out "$out" --sbatch "$tasks" >"$work/submit.sh"
cat "$work/submit.sh"
t0=$(date +%s.%N)
sh "$work/submit.sh"
for _ in $(seq 3600); do
    [ -z "$(squeue -h 2>/dev/null)" ] && break
    sleep 0.5
done
[ -z "$(squeue -h)" ] || { squeue; echo "FAIL: jobs still queued after 30 min"; exit 1; }
t1=$(date +%s.%N)
echo "array of $tasks tasks and the merge: $(awk "BEGIN { printf \"%.1f\", $t1 - $t0 }") s wall from submission to the merge's end"
cat "$out"/slurm-*.out
[ -f "$out/summary.md" ] || { echo "FAIL: the merge wrote no $out/summary.md"; cat "$work"/slurmctld.log | tail -20; exit 1; }

echo "== the same study in one run"
t0=$(date +%s.%N)
"$bin" study --preset "$preset" --seeds "$seeds" --size "$size" --out "$work/single"
t1=$(date +%s.%N)
echo "single run: $(awk "BEGIN { printf \"%.1f\", $t1 - $t0 }") s wall"
for f in episodes.csv summary.md; do
    cmp "$out/$f" "$work/single/$f" || { echo "FAIL: $f of the array differs from the single run"; exit 1; }
done
echo "array merge byte-identical to the single run (episodes.csv, summary.md)"

echo "== a finished shard is skipped with --resume"
SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_MAX="$tasks" SLURM_ARRAY_TASK_COUNT="$tasks" \
    "$bin" study --preset "$preset" --seeds "$seeds" --size "$size" --out "$out" --resume 2>&1 | tee "$work/resume.txt"
grep -q "skipped (--resume)" "$work/resume.txt" || { echo "FAIL: shard 2 was not skipped"; exit 1; }

echo "slurm test passed"
