#!/usr/bin/env bash
# A real SLURM test of `polymorph sweep --emit slurm`: a one-node cluster on this machine
# (Debian's slurm-wlm, with its own munged) runs the generated job array, and the `collect`
# table of that sweep must equal the table of the same sweep run locally, byte for byte.
#
# Needs root (it installs packages and runs slurmctld and slurmd as root). Everything it starts
# uses its own configuration, sockets, ports and state in a temporary folder, and is stopped on
# exit, whatever happens. It never skips: if SLURM cannot be installed or started, it fails.
#
#   .ci/slurm_test.sh            (PM=path/to/polymorph to test another binary; KEEP=1 keeps
#                                 the temporary folder; SLURM_TEST_PORT=N the first of two ports)
set -euo pipefail
cd "$(dirname "$0")/.."

fail() {
  echo "slurm test: FAILED: $*" >&2
  exit 1
}
say() { echo "slurm test: $*" >&2; }

[ "$(id -u)" = 0 ] || fail "must run as root (it installs slurm-wlm and starts slurmctld and slurmd as root)"

started=$(date +%s)

# 1. SLURM and munge, from Debian's packages.
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null ||
  ! command -v munged >/dev/null; then
  say "installing slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq || fail "apt-get update failed"
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null ||
    fail "apt-get install slurm-wlm munge failed"
fi
for b in slurmctld slurmd sbatch squeue sinfo scontrol munged munge; do
  command -v "$b" >/dev/null || fail "$b is missing after installing slurm-wlm and munge"
done

# 2. The polymorph binary.
PM=${PM:-$PWD/target/release/polymorph}
if [ ! -x "$PM" ]; then
  cargo build --release --quiet || fail "cargo build --release failed"
fi
PM=$(realpath "$PM")

work=$(mktemp -d /tmp/pm-slurm.XXXXXX)
chmod 755 "$work"
pids=()
job=""
cleanup() {
  local rc=$?
  if [ -n "$job" ]; then
    scancel "$job" 2>/dev/null || true
  fi
  # Stop what this script started, newest first: slurmd, slurmctld, munged.
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    kill "${pids[i]}" 2>/dev/null || true
  done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do
      kill -0 "$p" 2>/dev/null || break
      sleep 0.1
    done
    kill -9 "$p" 2>/dev/null || true
  done
  if [ "$rc" != 0 ]; then
    for log in "$work"/slurmctld.log "$work"/slurmd.log "$work"/munged.log; do
      [ -f "$log" ] && { echo "--- last lines of $log" >&2; tail -n 15 "$log" >&2; }
    done
  fi
  if [ "${KEEP:-0}" = 1 ] || [ "$rc" != 0 ]; then
    echo "slurm test: files kept in $work" >&2
  else
    rm -rf "$work"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# 3. munged on its own socket and key.
mkdir -p "$work/munge"
chmod 755 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
socket="$work/munge/munge.socket"
munged -F --key-file="$work/munge/munge.key" --socket="$socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munged.log" \
  --seed-file="$work/munge/munged.seed" >/dev/null 2>&1 &
pids+=($!)
for _ in $(seq 50); do
  [ -S "$socket" ] && break
  sleep 0.1
done
munge -S "$socket" -n | unmunge -S "$socket" >/dev/null 2>&1 || fail "munged does not answer on $socket"

# 4. A one-node cluster on localhost.
host=$(hostname -s)
cpus=$(nproc)
mem=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 8 / 10))
port=${SLURM_TEST_PORT:-16817}
for p in "$port" $((port + 1)); do
  if (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
    fail "port $p is in use (another SLURM?); set SLURM_TEST_PORT to the first of two free ports"
  fi
done
mkdir -p "$work/state" "$work/spool"
export SLURM_CONF="$work/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=pmtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
# A container: no cgroups, no accounting daemon.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SlurmdParameters=config_overrides
ReturnToService=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=pmtest Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -i -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" >"$work/slurmd.out" 2>&1 &
pids+=($!)
state=""
for _ in $(seq 60); do
  state=$(sinfo -h -N -n "$host" -o %t 2>/dev/null || true)
  case "$state" in
  idle*) break ;;
  down* | drain*) scontrol update nodename="$host" state=resume 2>/dev/null || true ;;
  esac
  for p in "${pids[@]}"; do
    kill -0 "$p" 2>/dev/null || fail "a daemon exited (see $work/*.out): $(cat "$work"/slurm*.out 2>/dev/null | tail -n 5)"
  done
  sleep 0.5
done
[ "${state%%[*~#]}" = idle ] || fail "the node $host did not become idle (state '${state:-none}')"
say "cluster up: node $host, $cpus CPUs, ${mem} MB, slurmctld on port $port"

# 5. The same sweep here and through SLURM.
model=tests/sweep_models/colony.pm
args=(--vary k=0.5,2 --vary g=1,3 --replicates 2 --seed 7)
"$PM" sweep "$model" "${args[@]}" -o "$work/local" --jobs 2 2>"$work/local.err" ||
  fail "the local sweep failed: $(tail -n 5 "$work/local.err")"
"$PM" sweep "$model" "${args[@]}" -o "$work/slurm" --emit slurm --time 00:05:00 --mem 200M 2>"$work/emit.err" ||
  fail "--emit slurm failed: $(cat "$work/emit.err")"
job=$(sbatch --parsable "$work/slurm/sweep.sbatch") || fail "sbatch refused $work/slurm/sweep.sbatch"
job=${job%%;*}
say "submitted job array $job ($(grep -c . "$work/slurm/sweep.csv") lines in sweep.csv)"
deadline=$(($(date +%s) + 180))
while [ -n "$(squeue -h -j "$job" -o %i 2>/dev/null)" ]; do
  [ "$(date +%s)" -lt "$deadline" ] || fail "the job array $job did not finish in 180 s: $(squeue -j "$job")"
  sleep 1
done
job=""

# 6. The tables must agree.
"$PM" collect "$work/local" 2>"$work/collect_local.err" || fail "collect of the local sweep failed"
"$PM" collect "$work/slurm" 2>"$work/collect_slurm.err" || fail "collect of the SLURM sweep failed"
cat "$work/collect_slurm.err" >&2
rows=$(($(wc -l <"$work/slurm/collect.csv") - 1))
[ "$rows" = 8 ] || fail "the SLURM table has $rows rows, not 8"
grep -q ",finished,0," "$work/slurm/collect.csv" || fail "no finished run in the SLURM table"
if ! cmp -s "$work/local/collect.csv" "$work/slurm/collect.csv"; then
  diff "$work/local/collect.csv" "$work/slurm/collect.csv" >&2 || true
  fail "the SLURM sweep's table differs from the local sweep's"
fi
for id in 0000 0007; do
  [ -s "$work/slurm/logs/run_$id.log" ] || fail "SLURM wrote no log $work/slurm/logs/run_$id.log"
done
say "OK: the job array's 8 runs match the local sweep's table ($(($(date +%s) - started)) s)"
