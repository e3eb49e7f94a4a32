#!/usr/bin/env bash
# Stops the cluster start.sh started (slurmd, slurmctld, munged) and removes its config.
set -uo pipefail
state="${XFACE_SLURM_DIR:-/tmp/xface-slurm}"
conf=/etc/slurm/slurm.conf
for daemon in slurmd slurmctld; do
    pkill -x "$daemon" || true
done
pkill -x munged || true
# Wait for them to go, so that a start.sh straight after starts new ones.
for _ in $(seq 1 50); do
    pgrep -x slurmd >/dev/null || pgrep -x slurmctld >/dev/null || pgrep -x munged >/dev/null || break
    sleep 0.2
done
if [ -e "$conf" ] && grep -qF "Written by Xface-rs tests/slurm/start.sh." "$conf"; then
    rm -f "$conf"
fi
rm -rf "$state"
