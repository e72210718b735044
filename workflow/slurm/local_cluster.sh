#!/usr/bin/env bash
# A real single-node SLURM cluster on this machine, for the workflow's integration test and for
# trying the slurm profile: munged + slurmctld + slurmd, all state under one directory.
#
#   workflow/slurm/local_cluster.sh install   # apt-get install slurm-wlm munge (Debian, as root)
#   workflow/slurm/local_cluster.sh start     # writes $REUSE_SLURM_DIR/slurm.conf, starts daemons
#   workflow/slurm/local_cluster.sh status    # sinfo + squeue
#   workflow/slurm/local_cluster.sh stop      # stops the daemons this script started
#
# Clients find the cluster through SLURM_CONF=$REUSE_SLURM_DIR/slurm.conf (printed by `start`);
# /etc/slurm/slurm.conf becomes a symlink to it unless a real configuration is installed there.
# MinJobAge is 300 s so that squeue still lists finished jobs when Snakemake polls it.
set -euo pipefail

DIR="${REUSE_SLURM_DIR:-/tmp/reuse-slurm}"
CONF="$DIR/slurm.conf"
HOST="$(hostname -s)"

die() { echo "local_cluster: $*" >&2; exit 1; }

install() {
    [ "$(id -u)" = 0 ] || die "install needs root (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq slurm-wlm munge >/dev/null
}

write_conf() {
    mkdir -p "$DIR/state" "$DIR/spool" "$DIR/munge"
    local cpus mem
    cpus="$(nproc)"
    mem="$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)"
    cat >"$CONF" <<EOF
ClusterName=reuse
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MinJobAge=300
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
NodeName=$HOST CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
}

start_munge() {
    # munged on its default socket (/run/munge/munge.socket.2), where slurm's auth/munge looks.
    if munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then return; fi
    [ -f /etc/munge/munge.key ] || die "/etc/munge/munge.key missing (is munge installed?)"
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge /etc/munge/munge.key
    chmod 0755 /run/munge
    runuser -u munge -- munged
    touch "$DIR/munge/started-here"
}

start() {
    command -v slurmctld >/dev/null || die "slurmctld not found: run '$0 install' first"
    write_conf
    # Job steps (srun inside a batch job) read the default /etc/slurm/slurm.conf whatever the
    # submitter's SLURM_CONF: point it here unless a real cluster config is installed.
    if [ ! -e /etc/slurm/slurm.conf ] || [ -L /etc/slurm/slurm.conf ]; then
        mkdir -p /etc/slurm
        ln -sfn "$CONF" /etc/slurm/slurm.conf
    fi
    start_munge
    export SLURM_CONF="$CONF"
    pgrep -F "$DIR/slurmctld.pid" >/dev/null 2>&1 || slurmctld -f "$CONF"
    pgrep -F "$DIR/slurmd.pid" >/dev/null 2>&1 || slurmd -f "$CONF"
    for _ in $(seq 1 60); do
        if sinfo -h -o '%t' 2>/dev/null | grep -Eq '^(idle|mix|alloc)'; then
            echo "SLURM_CONF=$CONF"
            return 0
        fi
        sleep 0.5
    done
    die "node did not become idle within 30 s; see $DIR/slurmctld.log and $DIR/slurmd.log"
}

stop() {
    for pidfile in "$DIR/slurmd.pid" "$DIR/slurmctld.pid"; do
        if [ -f "$pidfile" ]; then
            kill "$(cat "$pidfile")" 2>/dev/null || true
            rm -f "$pidfile"
        fi
    done
    if [ -f "$DIR/munge/started-here" ] && [ -f /run/munge/munged.pid ]; then
        kill "$(cat /run/munge/munged.pid)" 2>/dev/null || true
        rm -f "$DIR/munge/started-here"
    fi
}

status() {
    export SLURM_CONF="$CONF"
    sinfo
    squeue
}

case "${1:-}" in
    install) install ;;
    start) start ;;
    stop) stop ;;
    status) status ;;
    *) die "usage: $0 install|start|stop|status" ;;
esac
