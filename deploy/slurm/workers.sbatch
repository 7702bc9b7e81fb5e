#!/usr/bin/env bash
# tomsweep workers on a Slurm allocation: one worker per node, one slot per
# core Slurm gave the task. The coordinator runs elsewhere (a login or service
# host) on the same DDS domain; see docs/deploy.md.
#
#   sbatch --nodes=4 --export=ALL,TOMSWEEP_DOMAIN=7,TOMSWEEP_PEERS=coord,node[01-04] \
#          deploy/slurm/workers.sbatch
#
# Environment (all optional except the domain):
#   TOMSWEEP_DOMAIN   DDS domain id of the campaign (required)
#   TOMSWEEP_PEERS    every host of the campaign, comma-separated (unicast
#                     discovery); Slurm host lists like node[01-04] are
#                     expanded with `scontrol show hostnames`. Empty: use
#                     CYCLONEDDS_URI (e.g. the multicast file).
#   TOMSWEEP_INTERFACE  interface for --peers (e.g. ib0, eth0)
#   TOMSWEEP_SECURE   a folder on a shared file system holding the nodes'
#                     make-pki.sh folders (role worker; never the CA or the
#                     coordinator's folder); each node uses FOLDER/$(hostname)
#   TOMSWEEP_CACHE    per-node cache (default /tmp/tomsweep-$SLURM_JOB_ID)
#   TOMSWEEP_BIN      the tomsweep binary (default: tomsweep on PATH)
#   TOMSWEEP_ROLES    plan,train (default)
#
# Stopping: scancel (or the time limit, with the --signal below) sends
# SIGTERM; each worker cancels its running jobs and exits within seconds, and
# the coordinator hands those jobs to other workers at once (attempt + 1).
#SBATCH --job-name=tomsweep-workers
#SBATCH --ntasks-per-node=1
#SBATCH --exclusive
#SBATCH --signal=B:TERM@120
#SBATCH --output=tomsweep-workers-%j.out
set -euo pipefail

: "${TOMSWEEP_DOMAIN:?set TOMSWEEP_DOMAIN to the DDS domain id of the campaign}"
bin="${TOMSWEEP_BIN:-tomsweep}"
cache="${TOMSWEEP_CACHE:-/tmp/tomsweep-${SLURM_JOB_ID:-$$}}"
roles="${TOMSWEEP_ROLES:-plan,train}"

net=()
if [[ -n "${TOMSWEEP_PEERS:-}" ]]; then
  peers="$TOMSWEEP_PEERS"
  if [[ "$peers" == *"["* ]] && command -v scontrol >/dev/null; then
    peers="$(scontrol show hostnames "$peers" | paste -sd, -)"
  fi
  net+=(--peers "$peers")
  [[ -n "${TOMSWEEP_INTERFACE:-}" ]] && net+=(--interface "$TOMSWEEP_INTERFACE")
fi
[[ -n "${TOMSWEEP_SECURE:-}" ]] && net+=(--secure "$TOMSWEEP_SECURE")

# Slots = the cores Slurm gave this node's task.
slots="${SLURM_CPUS_ON_NODE:-0}"

# The batch shell forwards SIGTERM to the step (srun passes it to every
# worker) and waits for the workers to finish stopping.
srun --ntasks-per-node=1 --kill-on-bad-exit=0 \
  "$bin" worker --domain "$TOMSWEEP_DOMAIN" "${net[@]}" --slots "$slots" --roles "$roles" \
  --cache "$cache" &
step=$!
trap 'kill -TERM "$step" 2>/dev/null || true' TERM INT
wait "$step" || true   # returns early when the trap fires
wait "$step"
