#!/usr/bin/env bash
# Self-test of scripts/slurm_local.sh: start a private Slurm cluster in a temporary folder,
# run a 4-task job array plus a job that depends on it (afterok) and gathers its outputs,
# check the files, tear the cluster down. Installs nothing.
# Exit 0 pass, 1 fail (with the daemon logs), 77 skip (Slurm/munge missing or not root).
set -euo pipefail
harness="$(cd "$(dirname "$0")/.." && pwd)/scripts/slurm_local.sh"
dir=$(mktemp -d)

cleanup() { bash "$harness" stop "$dir" || true; rm -rf "$dir"; }
fail() {
  echo "FAIL: $*" >&2
  for j in ${array:-} ${gather:-}; do scontrol -o show job "$j" || true; done |
    sed -E 's/^(JobId=[^ ]+( ArrayJobId=[^ ]+ ArrayTaskId=[^ ]+)?).*(JobState=.* Dependency=[^ ]+).*(ExitCode=[^ ]+).*/\1 \3 \4/' >&2
  for f in "$dir"/job/slurm-*.out "$dir"/slurmctld.log "$dir"/slurmd.log; do
    [ -f "$f" ] && { echo "----- $f"; cat "$f"; }
  done >&2
  exit 1
}
trap cleanup EXIT
trap 'exit 130' INT # so that the EXIT trap runs on ^C / kill too
trap 'exit 143' TERM

rc=0
bash "$harness" start "$dir" || rc=$?
[ "$rc" = 77 ] && { echo "SKIP: no local Slurm" >&2; exit 77; }
[ "$rc" = 0 ] || exit 1
eval "$(bash "$harness" env "$dir")"

mkdir "$dir/job"
# shellcheck disable=SC2016 # $SLURM_ARRAY_TASK_ID is expanded by the job, not here
array=$(sbatch --parsable --array=0-3 --chdir="$dir/job" --output="$dir/job/slurm-%A_%a.out" \
  --wrap 'echo $SLURM_ARRAY_TASK_ID > out.$SLURM_ARRAY_TASK_ID') || fail "sbatch array"
gather=$(sbatch --parsable --dependency="afterok:$array" --chdir="$dir/job" \
  --output="$dir/job/slurm-%j.out" --wrap 'cat out.0 out.1 out.2 out.3 > gathered') ||
  fail "sbatch gather"
echo "submitted array $array, gather $gather"

# squeue lists only pending/running jobs (and this cluster has no others): wait until the
# queue is empty, 60 s at most. A failing squeue (slurmctld gone) does not count as empty.
queue=
for _ in $(seq 120); do
  queue=$(squeue -h -o %i) && [ -z "$queue" ] && break
  sleep 0.5
done
[ -z "$queue" ] || fail "jobs still queued after 60 s: $queue"

# Finished jobs stay known to slurmctld for MinJobAge (300 s): all five must be COMPLETED.
# (scontrol show job on the array id lists one line per task.)
states=$(for j in "$array" "$gather"; do scontrol -o show job "$j"; done |
  grep -o 'JobState=[A-Z_]*' | sort | uniq -c | xargs) || true
[ "$states" = "5 JobState=COMPLETED" ] || fail "job states: $states"

for i in 0 1 2 3; do
  [ "$(cat "$dir/job/out.$i" 2>/dev/null)" = "$i" ] || fail "out.$i is wrong or missing"
done
[ "$(cat "$dir/job/gathered" 2>/dev/null)" = "$(printf '0\n1\n2\n3')" ] || fail "gathered is wrong or missing"
echo "PASS: array $array (4 tasks) and dependent job $gather completed"
