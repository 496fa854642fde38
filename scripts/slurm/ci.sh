#!/bin/bash
# The README's SLURM job array, run for real on a throwaway single-node SLURM.
#
# Brings up munged, slurmctld and slurmd under a temporary directory (nothing under /etc is
# touched), then, through scripts/slurm/array.sh exactly as the README gives it:
#   1. a 3-task basin array and a 3-task atlas array (sbatch --wait), merged with `biped merge`
#      and compared byte for byte with the unsharded runs;
#   2. a basin array whose task 2 is killed mid-run (scancel, once its checkpoint holds part of
#      its grid), then re-run alone with --resume; the merge must still equal the unsharded run.
# Stops only the daemons it started, by their pid files. Exits 0 only if all of that held.
#
# Needs: slurm-wlm and munge (Debian packages; .ci/run installs them), root, and the biped binary
# (BIPED; by default target/release/biped, brought up to date with cargo build).
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$PWD
if [ -z "${BIPED:-}" ]; then
    cargo build --release -q -p biped-cli
    BIPED=$repo/target/release/biped
fi
export BIPED

start=$(date +%s)
T=$(mktemp -d /tmp/biped-slurm.XXXXXX)
chmod 755 "$T"
say() { printf '== slurm: %s\n' "$*"; }
fail() { printf 'slurm ci FAILED: %s\n' "$*" >&2; exit 1; }

stop_daemons() {
    local pidfile pid
    for pidfile in "$T/slurmd.pid" "$T/slurmctld.pid" "$T/munge/munged.pid"; do
        [ -f "$pidfile" ] || continue
        pid=$(cat "$pidfile")
        kill "$pid" 2>/dev/null || true
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" 2>/dev/null || true
    done
}
on_exit() {
    local rc=$?
    if [ "$rc" -ne 0 ]; then
        for log in "$T"/*.log "$T"/munge/*.log; do
            [ -f "$log" ] && { echo "--- $log (last 20 lines)"; tail -20 "$log"; }
        done
    fi
    stop_daemons
    rm -rf "$T"
    exit "$rc"
}
trap on_exit EXIT

# --- munge: a fresh key and a daemon of our own, on our own socket ---------------------------
mkdir -p "$T/munge"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none
chown -R munge:munge "$T/munge"
chmod 711 "$T/munge"  # munged wants execute for all on its socket directory
chmod 400 "$T/munge/munge.key"
sock="$T/munge/munge.socket"
runuser -u munge -- munged --key-file="$T/munge/munge.key" --socket="$sock" \
    --pid-file="$T/munge/munged.pid" --log-file="$T/munge/munged.log" \
    --seed-file="$T/munge/munged.seed"
for _ in $(seq 50); do [ -S "$sock" ] && break; sleep 0.1; done
[ -S "$sock" ] || fail "munged did not start"

# --- slurm: one node, one partition, no accounting, everything under $T -----------------------
host=$(hostname -s)
cpus=$(nproc)
mkdir -p "$T/state" "$T/spool"
conf="$T/slurm.conf"
cat > "$conf" <<CONF
ClusterName=biped-ci
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=300
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$conf"
slurmctld -f "$conf"
slurmd -f "$conf"
for _ in $(seq 100); do
    state=$(sinfo -h -N -o '%T' 2>/dev/null | head -1 || true)
    case "$state" in idle*|mix*|alloc*) break ;; esac
    sleep 0.2
done
case "$state" in idle*|mix*|alloc*) ;; *) fail "node not up (state: ${state:-none})" ;; esac
say "up in $(( $(date +%s) - start )) s: node $host, $cpus CPUs"

# --- the README's array job -------------------------------------------------------------------
W="$T/work"
mkdir -p "$W"
array=$repo/scripts/slurm/array.sh
basin_args=(basin --preset compass-gait --model compass-gait --steps 15)
atlas_args=(atlas --preset compass-gait --a walker.slope=0.03:0.07:5 --b walker.hip_mass=0.3:0.7:3)

# sbatch an array of tasks LIST (e.g. 1-3, or 2) of N shards into OUT and wait for it to end.
# Prints the job id. --wait makes sbatch exit non-zero if any task failed.
submit() {
    local list=$1 n=$2 out=$3
    shift 3
    sbatch --parsable --array="$list" --cpus-per-task=1 --chdir="$W" \
        --output="$W/slurm-%A_%a.out" "$@" "$array" "$n" "$out" "${grid_args[@]}"
}

# Every file of a grid result (CSV, JSON and the figures) must be identical, byte for byte.
same() {
    local want=$1 got=$2 f
    for f in "$want"/*; do
        cmp -s "$f" "$got/$(basename "$f")" || fail "$got/$(basename "$f") differs from the unsharded $f"
    done
    say "${got#"$W"/}: $(cd "$want" && ls | tr '\n' ' ')identical to the unsharded run"
}

for kind in basin atlas; do
    t0=$(date +%s)
    if [ "$kind" = basin ]; then grid_args=("${basin_args[@]}"); else grid_args=("${atlas_args[@]}"); fi
    "$BIPED" "${grid_args[@]}" --out "$W/$kind-unsharded" >/dev/null
    submit 1-3 3 "$W/$kind" --wait >/dev/null || fail "the $kind array failed"
    "$BIPED" merge "$W/$kind"/shard* --out "$W/$kind/all" >/dev/null
    same "$W/$kind-unsharded" "$W/$kind/all"
    say "$kind: 3-task array, merge and comparison in $(( $(date +%s) - t0 )) s"
done

# --- a task killed mid-run, then re-run alone ---------------------------------------------------
# A grid slow enough (a few seconds a shard) to be caught in the middle.
t0=$(date +%s)
grid_args=(basin --preset gait5 --x=0.09:0.14:41 --y=-0.8:-0.3:41 --steps 30)
"$BIPED" "${grid_args[@]}" --out "$W/killed-unsharded" >/dev/null
job=$(submit 1-3 3 "$W/killed")
# Wait until task 2 is running and its checkpoint holds part of its grid, then kill it.
part="$W/killed/shard2/basin.partial"
for _ in $(seq 600); do
    st=$(squeue -h -j "${job}_2" -o '%T' 2>/dev/null || true)
    [ "$st" = RUNNING ] && [ -f "$part" ] && [ "$(wc -l < "$part")" -ge 3 ] && break
    sleep 0.05
done
[ "$st" = RUNNING ] || fail "task 2 never ran (state ${st:-gone})"
scancel --signal=KILL "${job}_2"
# Wait for the whole array to end.
for _ in $(seq 600); do
    [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break
    sleep 0.2
done
scontrol show job "${job}_2" | grep -q 'JobState=CANCELLED' || fail "task 2 was not cancelled"
[ -f "$W/killed/shard2/basin.csv" ] && fail "task 2 finished before it could be killed"
[ -f "$W/killed/shard2/INCOMPLETE" ] || fail "the killed shard is not marked INCOMPLETE"
kept=$(( $(wc -l < "$part") - 1 ))
total=$(head -1 "$part" | sed -n 's/.*"points":\([0-9]*\).*/\1/p')
[ "$kept" -ge 1 ] && [ "$kept" -lt "$total" ] || fail "the checkpoint holds $kept of ${total:-?} points"
say "task ${job}_2 killed mid-run with $kept of its $total points checkpointed"
# A merge of the unfinished shards is refused.
if "$BIPED" merge "$W/killed"/shard* --out "$W/killed/early" >/dev/null 2>&1; then
    fail "merge accepted an unfinished shard"
fi
# Re-run task 2 alone, with the same N and arguments plus --resume.
grid_args+=(--resume)
submit 2 3 "$W/killed" --wait >/dev/null || fail "the re-run of task 2 failed"
[ -f "$W/killed/shard2/INCOMPLETE" ] && fail "the resumed shard is still marked INCOMPLETE"
"$BIPED" merge "$W/killed"/shard* --out "$W/killed/all" >/dev/null
same "$W/killed-unsharded" "$W/killed/all"
say "killed task re-run, merge and comparison in $(( $(date +%s) - t0 )) s"

say "all checks held in $(( $(date +%s) - start )) s"
