#!/usr/bin/env bash
# Starts a one-node Slurm cluster on this machine (as root): munge with a key, slurmctld and
# slurmd from slurm.conf.in, state under $XFACE_SLURM_DIR (default /tmp/xface-slurm). Waits
# until `sinfo` shows the node idle. Needs Debian's slurm-wlm and munge; `stop.sh` stops it.
#
#     sudo tests/slurm/start.sh && sbatch --wrap hostname
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
state="${XFACE_SLURM_DIR:-/tmp/xface-slurm}"
conf=/etc/slurm/slurm.conf
marker="Written by Xface-rs tests/slurm/start.sh."

if [ -e "$conf" ] && ! grep -qF "$marker" "$conf"; then
    echo "start.sh: $conf exists and is not ours; not replacing it" >&2
    exit 1
fi
mkdir -p "$state"/{ctld,spool,log} /etc/slurm

# munge: a key, and the daemon as its own user.
if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
mkdir -p /run/munge /var/lib/munge /var/log/munge
chown munge:munge /run/munge /var/lib/munge /var/log/munge
if ! pgrep -x munged >/dev/null; then
    runuser -u munge -- /usr/sbin/munged
fi

memory=$(awk '/MemTotal/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)
sed -e "s|@HOST@|$(hostname)|g" -e "s|@CPUS@|$(nproc)|" -e "s|@MEMORY@|$memory|" \
    -e "s|@STATE@|$state|g" "$here/slurm.conf.in" > "$conf"

pgrep -x slurmctld >/dev/null || (slurmctld -D > "$state/log/slurmctld.out" 2>&1 &)
pgrep -x slurmd >/dev/null || (slurmd -D -N localhost > "$state/log/slurmd.out" 2>&1 &)

for _ in $(seq 1 60); do
    if sinfo -h -N -o '%T' 2>/dev/null | grep -qx idle; then
        echo "slurm: node localhost idle ($(nproc) CPUs, ${memory} MB), state in $state"
        exit 0
    fi
    sleep 0.5
done
echo "start.sh: the node did not come up idle; logs in $state/log" >&2
sinfo -N >&2 || true
exit 1
