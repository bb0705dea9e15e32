#!/usr/bin/env bash
# Brings up a single-node Slurm on this machine from Debian's packages (slurmctld, slurmd,
# munge), for trying the sweep recipe; as root. `stop` stops it again.
#
#   apt-get install slurm-wlm munge
#   bash deploy/slurm/single-node.sh [start|stop]
set -euo pipefail
case "${1:-start}" in
  stop)
    pkill -x slurmd 2>/dev/null || true
    pkill -x slurmctld 2>/dev/null || true
    pkill -x munged 2>/dev/null || true
    exit 0
    ;;
  start) ;;
  *) echo "usage: single-node.sh [start|stop]" >&2; exit 2 ;;
esac
for cmd in slurmctld slurmd munged sbatch; do
  command -v "$cmd" >/dev/null || { echo "single-node.sh: $cmd not found (apt-get install slurm-wlm munge)" >&2; exit 2; }
done
host="$(hostname -s)"
cpus="$(nproc)"
mem_mb=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512 ))
mkdir -p /etc/munge /var/log/munge /run/munge /var/lib/munge /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown -R munge:munge /etc/munge /var/log/munge /run/munge /var/lib/munge 2>/dev/null || true
chmod 0400 /etc/munge/munge.key
pgrep -x munged >/dev/null || su -s /bin/sh munge -c /usr/sbin/munged || /usr/sbin/munged --force
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=tandem
SlurmctldHost=$host
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmdSpoolDir=/var/spool/slurmd
StateSaveLocation=/var/spool/slurmctld
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ReturnToService=2
MinJobAge=600
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
pgrep -x slurmctld >/dev/null || slurmctld
pgrep -x slurmd >/dev/null || slurmd
for _ in $(seq 1 30); do
  if sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then
    echo "single-node Slurm up on $host ($cpus CPUs)"
    exit 0
  fi
  sleep 1
done
echo "single-node.sh: the node did not come up; see /var/log/slurm/" >&2
sinfo >&2 || true
exit 1
