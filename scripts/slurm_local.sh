#!/usr/bin/env bash
# A private single-node Slurm cluster (slurm-wlm 22.05 + munge) living entirely in DIR:
# its own munge key and socket, slurm.conf, state, spool, logs and random free ports.
# Nothing under /etc is read or changed and no system service is touched.
#
#   scripts/slurm_local.sh start DIR   # start munged, slurmctld, slurmd; wait until the node is idle
#   eval "$(scripts/slurm_local.sh env DIR)"   # export SLURM_CONF=DIR/slurm.conf for sbatch/squeue/...
#   scripts/slurm_local.sh stop DIR    # cancel its jobs, stop the three daemons, wait for them to exit
#
# Exit status 77 ("skip") when slurmctld/slurmd/munged are missing or we are not root
# (slurmd must be root to start jobs); 1 on any other failure, after printing the logs and
# stopping whatever it had started. DIR should be a dedicated folder (e.g. mktemp -d): start
# creates it and makes it mode 0711, and it must be short, as the munge socket path has to
# fit in a unix socket name (108 bytes).
# stop only signals pids recorded in DIR whose command line names DIR, so it never hits
# a process it did not start (the daemons get "-f DIR/slurm.conf" / "--socket=DIR/..." for that).
set -euo pipefail

usage() { echo "usage: $0 start|stop|env DIR" >&2; exit 2; }
[ $# -eq 2 ] || usage
cmd=$1
[ "$cmd" = start ] && mkdir -p "$2"
dir=$(cd "$2" 2>/dev/null && pwd) || dir=$2
conf=$dir/slurm.conf
log() { echo "slurm_local: $*" >&2; }

# A failed start: show the logs, stop what was started, exit 1.
die() {
  local f
  log "$*"
  for f in "$dir"/munged.log "$dir"/slurmctld.log "$dir"/slurmd.log; do
    [ -f "$f" ] && { echo "----- $f (last 40 lines)"; tail -n 40 "$f"; }
  done >&2
  stop
  exit 1
}

# Whether PID is alive and its command line mentions a file in $dir (a zombie's is empty).
ours() { [ -n "$1" ] && tr '\0' ' ' <"/proc/$1/cmdline" 2>/dev/null | grep -qF -- "$dir/"; }
# The pid recorded in FILE, if it is one of ours.
our_pid() {
  local pid
  pid=$(cat "$1" 2>/dev/null) && ours "$pid" && echo "$pid"
}

# A random TCP port in 20000-29999 that nothing listens on (0 or 1 args: the port to avoid).
free_port() {
  local p
  for _ in $(seq 50); do
    p=$((20000 + RANDOM % 10000))
    [ "$p" != "${1:-}" ] || continue
    (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || { echo "$p"; return; }
  done
  return 1
}

start() {
  local b
  export PATH=$PATH:/usr/sbin:/sbin # the daemons live in sbin, often not in a user's PATH
  for b in slurmctld slurmd munged; do
    command -v "$b" >/dev/null ||
      { log "$b is not installed (apt-get install slurm-wlm munge); skipping"; exit 77; }
  done
  [ "$(id -u)" = 0 ] || { log "must run as root (slurmd needs it to launch jobs); skipping"; exit 77; }
  [ ${#dir} -le 80 ] || { log "DIR is too long for the munge socket path: $dir"; exit 1; }
  if our_pid "$dir/slurmctld.pid" >/dev/null || our_pid "$dir/munged.pid" >/dev/null; then
    log "a cluster is already running in $dir"; exit 1
  fi
  mkdir -p "$dir/state" "$dir/spool"
  # munged refuses a socket whose directory (or a parent) is not searchable by all, and
  # files in group/world-writable directories; mktemp -d makes 0700.
  chmod 0711 "$dir"

  # --- munge: own key, socket, pid, log and seed, all in DIR.
  rm -f "$dir/munge.key"
  mungekey --create --keyfile="$dir/munge.key" 2>/dev/null ||
    dd if=/dev/urandom of="$dir/munge.key" bs=1024 count=1 status=none
  chmod 0400 "$dir/munge.key"
  munged --socket="$dir/munge.sock" --key-file="$dir/munge.key" --pid-file="$dir/munged.pid" \
    --log-file="$dir/munged.log" --seed-file="$dir/munged.seed" || die "munged failed to start"
  munge -n -S "$dir/munge.sock" | unmunge -S "$dir/munge.sock" >/dev/null ||
    die "munge round trip failed"

  # --- slurm.conf. The node line is what slurmd detects here (CPUs, sockets, RealMemory);
  # NodeAddr/SlurmctldHost address 127.0.0.1 so the host name need not resolve.
  local node nodeline cport dport
  nodeline=$(slurmd -C | grep '^NodeName=') || die "slurmd -C printed no NodeName line"
  node=${nodeline%% *} node=${node#NodeName=}
  cport=$(free_port) || die "no free port found"
  dport=$(free_port "$cport") || die "no free port found"
  : >"$dir/plugstack.conf" # otherwise /etc/slurm/plugstack.conf would be read
  cat >"$conf" <<EOF
ClusterName=local
SlurmctldHost=$node(127.0.0.1)
# Ports away from the defaults 6817/6818 so a system Slurm (or another copy) never collides.
SlurmctldPort=$cport
SlurmdPort=$dport
# Our own munged, not /run/munge; cred/munge reads the socket from AuthInfo too.
AuthType=auth/munge
AuthInfo=socket=$dir/munge.sock
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
PlugStackConfig=$dir/plugstack.conf
# No cgroups: works in containers and needs no cgroup.conf.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
# Schedule right after each submit/completion rather than batching for 3 s (the default),
# so short test jobs and their dependents start without idle gaps.
SchedulerParameters=batch_sched_delay=0
# A job whose dependency can never be met (afterok on a failed job) is cancelled instead of
# pending forever, so a failing test ends quickly.
DependencyParameters=kill_invalid_depend
# The node comes back idle by itself after a restart or an unexpected reboot.
ReturnToService=2
MailProg=/bin/true
$nodeline NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF

  # --- daemons (they fork; their pid files are the record stop uses). "-f $conf" also tags
  # their command lines with DIR.
  export SLURM_CONF=$conf
  slurmctld -f "$conf" || die "slurmctld failed to start"
  slurmd -f "$conf" -N "$node" || die "slurmd failed to start"

  local state=
  for _ in $(seq 120); do
    state=$(timeout 5 sinfo -h -o %T 2>/dev/null || true)
    [ "$state" = idle ] && { log "cluster up in $dir (node $node, ports $cport/$dport)"; return; }
    sleep 0.5
  done
  die "node not idle after 60 s (state: '$state')"
}

stop() {
  local pid pids=() f
  export SLURM_CONF=$conf PATH=$PATH:/usr/sbin:/sbin
  # Cancel our own jobs first, so no slurmstepd of this cluster outlives slurmd.
  if our_pid "$dir/slurmctld.pid" >/dev/null; then
    local jobs
    jobs=$(timeout 10 squeue -h -o %A 2>/dev/null || true)
    if [ -n "$jobs" ]; then
      # shellcheck disable=SC2086
      timeout 10 scancel $jobs 2>/dev/null || true
      for _ in $(seq 30); do
        [ -z "$(timeout 5 squeue -h -o %A 2>/dev/null)" ] && break
        sleep 0.5
      done
    fi
  fi
  # slurmd and slurmctld before munged, which they use while shutting down.
  for f in slurmd slurmctld munged; do
    pid=$(our_pid "$dir/$f.pid") && kill -TERM "$pid" 2>/dev/null && pids+=("$pid")
  done
  # Wait up to 20 s for them to exit, then SIGKILL what is left.
  for _ in $(seq 100); do
    local alive=()
    for pid in ${pids[@]+"${pids[@]}"}; do ours "$pid" && alive+=("$pid"); done
    [ ${#alive[@]} -eq 0 ] && return 0
    sleep 0.2
  done
  log "still running after 20 s, killing: ${alive[*]}"
  kill -KILL "${alive[@]}" 2>/dev/null || true
}

case $cmd in
  start) start ;;
  stop) stop ;;
  env) echo "export SLURM_CONF=$(printf %q "$conf")" ;;
  *) usage ;;
esac
