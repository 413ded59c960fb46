#!/usr/bin/env bash
# A one-node Slurm cluster for the tests, on this machine, from Debian's slurm-wlm and munge: a generated munge key,
# munged, slurmctld and slurmd with a generated slurm.conf, all under one scratch folder and on free ports. Source
# this file, then:
#   slurm_cluster_start DIR    starts the daemons (DIR: an empty folder of theirs), exports SLURM_CONF, waits for the
#                              node to be idle; fails, printing the daemons' logs, when they do not come up
#   slurm_cluster_stop         stops exactly the daemons it started (by their pids), waits for them to exit
#   slurm_wait_job JOBID [S]   waits until no task of the job is pending or running (at most S seconds, default 900)
# Nothing is installed or changed outside DIR; a missing slurmctld, slurmd, munged or sbatch is an error, not a skip.

slurm_cluster_pids=()

slurm_free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1]); s.close()'
}

slurm_cluster_logs() {
  local f
  for f in "$slurm_cluster_dir"/*.log; do
    echo "---- $f" >&2
    tail -n 30 "$f" >&2 || true
  done
}

slurm_cluster_start() {
  slurm_cluster_dir="$(cd "$1" && pwd)"
  local d="$slurm_cluster_dir" tool
  for tool in munged slurmctld slurmd sbatch squeue scancel sinfo python3; do
    command -v "$tool" >/dev/null || { echo "slurm_cluster: $tool is not installed (scripts/setup.sh installs slurm-wlm and munge)" >&2; return 1; }
  done
  mkdir -p "$d/state" "$d/spool"
  chmod 700 "$d"
  head -c 1024 /dev/urandom >"$d/munge.key"
  chmod 400 "$d/munge.key"
  munged --force --key-file="$d/munge.key" --socket="$d/munge.sock" --pid-file="$d/munged.pid" \
    --log-file="$d/munged.log" --seed-file="$d/munged.seed"
  slurm_cluster_pids+=("$(cat "$d/munged.pid")")
  local user cpus memory
  user="$(id -un)"
  cpus="$(nproc)"
  memory="$(awk '/^MemTotal:/ { print int($2 / 1024 * 0.8) }' /proc/meminfo)" # MB; Slurm's default is 1

  cat >"$d/slurm.conf" <<CONF
ClusterName=facsmaptest
SlurmctldHost=localhost
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$d/munge.sock
CredType=cred/munge
SlurmctldPort=$(slurm_free_port)
SlurmdPort=$(slurm_free_port)
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/slurmctld.log
SlurmdLogFile=$d/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
KillWait=5
NodeName=facsmapnode NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=facsmaptest Nodes=facsmapnode Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF="$d/slurm.conf"
  slurmctld -D -i -f "$SLURM_CONF" >>"$d/slurmctld.out" 2>&1 &
  slurm_cluster_pids+=("$!")
  slurmd -D -N facsmapnode -f "$SLURM_CONF" >>"$d/slurmd.out" 2>&1 &
  slurm_cluster_pids+=("$!")
  local i
  for ((i = 0; i < 60; i++)); do
    if sinfo -h -N -o '%T' 2>/dev/null | grep -qx idle; then
      return 0
    fi
    sleep 1
  done
  echo "slurm_cluster: the node did not become idle in 60 s" >&2
  slurm_cluster_logs
  return 1
}

slurm_cluster_stop() {
  local pid i
  for pid in "${slurm_cluster_pids[@]}"; do
    kill "$pid" 2>/dev/null || true
  done
  for pid in "${slurm_cluster_pids[@]}"; do
    for ((i = 0; i < 100; i++)); do
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.1
    done
    kill -9 "$pid" 2>/dev/null || true
  done
  slurm_cluster_pids=()
}

slurm_wait_job() {
  local job="$1" limit="${2:-900}" i
  for ((i = 0; i < limit; i++)); do
    if [[ -z "$(squeue -h -j "$job" -o '%i' 2>/dev/null)" ]]; then
      return 0
    fi
    sleep 1
  done
  echo "slurm_cluster: job $job still queued or running after $limit s" >&2
  squeue >&2 || true
  return 1
}
