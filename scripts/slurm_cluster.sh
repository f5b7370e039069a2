#!/usr/bin/env bash
# A throwaway single-node Slurm cluster on this machine, for tests that submit real jobs
# (tests/sweep_slurm.rs): slurmctld and slurmd on localhost, with a slurm.conf, state,
# spool, logs and pid files all of their own under one directory, so no global
# /etc/slurm config is needed or touched. No accounting: sbatch/squeue/scontrol work,
# sacct does not (finished jobs are in DIR/log/jobcomp.txt, and `scontrol show job`
# keeps them for MinJobAge seconds).
#
#   bash scripts/slurm_cluster.sh install     installs Debian's slurm-wlm and munge (apt,
#                                             only if slurmctld is missing) and a munge key
#   bash scripts/slurm_cluster.sh start DIR   writes DIR/slurm.conf, starts munged (unless
#                                             it is already up), slurmctld and slurmd, waits
#                                             until the node is idle, and prints one line
#                                             on stdout: export SLURM_CONF=DIR/slurm.conf
#                                             (for `eval`); progress goes to stderr
#   bash scripts/slurm_cluster.sh stop DIR    cancels its jobs, stops the slurmd and
#                                             slurmctld started from DIR, and munged if
#                                             start started it; safe to call twice and
#                                             after a failed start
#
# Needs: root (the daemons run as root, SlurmUser=root), Debian's slurm-wlm (22.05 on
# Debian 12) and munge; no systemd. Environment: SLURM_CLUSTER_TIMEOUT (seconds start
# waits for the node, default 60), SLURM_CLUSTER_PORT (slurmctld's port, slurmd's is the
# next one; default: the first free pair from 6817).
#
# munged is shared by the whole machine (its socket is /run/munge/munge.socket.2): two
# clusters at once share it, and whichever started it stops it.
set -euo pipefail

# stdout is only for the export line: everything else goes to stderr.
exec 3>&1 1>&2

log() { echo "slurm_cluster: $*" >&2; }
die() { echo "slurm_cluster: error: $*" >&2; exit 1; }

usage() {
    echo "usage:" >&2
    sed -n '9,20s/^# \{0,1\}//p' "$0" >&2
    exit 2
}

# --- install ------------------------------------------------------------------------------

ensure_munge_key() {
    local key=/etc/munge/munge.key
    if [ ! -s "$key" ]; then
        log "creating munge key $key"
        install -d -m 0700 /etc/munge
        if command -v mungekey >/dev/null 2>&1; then
            mungekey --create --keyfile="$key" --force
        elif command -v create-munge-key >/dev/null 2>&1; then
            create-munge-key -f
        else
            dd if=/dev/urandom of="$key" bs=1 count=1024 status=none
        fi
    fi
    chown munge:munge /etc/munge "$key"
    chmod 0700 /etc/munge
    chmod 0400 "$key"
}

cmd_install() {
    if command -v slurmctld >/dev/null 2>&1 && command -v slurmd >/dev/null 2>&1 &&
        command -v sbatch >/dev/null 2>&1 && command -v munged >/dev/null 2>&1; then
        :
    else
        [ "$(id -u)" = 0 ] || die "install needs root (apt-get install slurm-wlm munge)"
        # Keep apt's postinst from starting services (there is no systemd to start them).
        local policy=/usr/sbin/policy-rc.d
        if [ ! -e "$policy" ]; then
            printf '#!/bin/sh\nexit 101\n' >"$policy"
            chmod 0755 "$policy"
            trap 'rm -f /usr/sbin/policy-rc.d' EXIT
        fi
        export DEBIAN_FRONTEND=noninteractive
        local apt_install=(apt-get install -y -qq --no-install-recommends
            -o Dpkg::Options::=--force-confdef -o Dpkg::Options::=--force-confold
            slurm-wlm munge)
        # A fresh container has no package lists; stale ones may name removed versions.
        if ! compgen -G '/var/lib/apt/lists/*_Packages*' >/dev/null; then
            apt-get update -qq
        fi
        log "installing slurm-wlm and munge (apt)"
        if ! "${apt_install[@]}" >/dev/null; then
            apt-get update -qq
            "${apt_install[@]}" >/dev/null
        fi
        command -v slurmctld >/dev/null 2>&1 || die "slurmctld still missing after apt-get install slurm-wlm"
    fi
    ensure_munge_key
}

# --- helpers ------------------------------------------------------------------------------

# proc_is PID NAME: PID is a live (not zombie) process called NAME.
proc_is() {
    local stat
    [ "$(cat "/proc/$1/comm" 2>/dev/null)" = "$2" ] || return 1
    stat=$(cat "/proc/$1/stat" 2>/dev/null) || return 1
    stat=${stat##*) }
    [ "${stat%% *}" != Z ]
}

# pid_alive PIDFILE NAME: the pid in PIDFILE is a live process called NAME.
pid_alive() {
    local pid
    [ -s "$1" ] || return 1
    pid=$(cat "$1" 2>/dev/null) || return 1
    [[ "$pid" =~ ^[0-9]+$ ]] || return 1
    proc_is "$pid" "$2"
}

# stop_pid PIDFILE NAME: SIGTERM, wait up to 5 s for the process to end (the daemons remove
# their pid file first and take a while to exit), then SIGKILL; removes PIDFILE.
stop_pid() {
    local pidfile=$1 name=$2 pid i
    if pid_alive "$pidfile" "$name"; then
        pid=$(cat "$pidfile")
        log "stopping $name (pid $pid)"
        kill -TERM "$pid" 2>/dev/null || true
        for ((i = 0; i < 50; i++)); do
            proc_is "$pid" "$name" || break
            sleep 0.1
        done
        if proc_is "$pid" "$name"; then
            log "$name (pid $pid) still running 5 s after SIGTERM: SIGKILL"
            kill -KILL "$pid" 2>/dev/null || true
            for ((i = 0; i < 20; i++)); do
                proc_is "$pid" "$name" || break
                sleep 0.1
            done
        fi
    fi
    rm -f "$pidfile"
}

munge_works() { munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; }

port_in_use() { (: </dev/tcp/127.0.0.1/"$1") 2>/dev/null; }

# abs_dir DIR: DIR made absolute (created if needed).
abs_dir() {
    mkdir -p "$1"
    (cd "$1" && pwd -P)
}

# detached LOG CMD...: runs CMD (a daemon that forks) with stdin from /dev/null, stdout and
# stderr appended to LOG and every other descriptor closed, so that the daemon holds no
# pipe of the caller's open (a caller reading our stdout or stderr to the end would hang).
detached() {
    local out=$1
    shift
    (
        local fd
        for fd in /proc/self/fd/*; do
            fd=${fd##*/}
            if [ "$fd" -gt 2 ]; then eval "exec $fd>&-"; fi
        done
        exec "$@" </dev/null >>"$out" 2>&1
    )
}

log_tails() {
    local f
    for f in "$@"; do
        [ -s "$f" ] || continue
        echo "----- last lines of $f -----" >&2
        tail -n 15 "$f" >&2
    done
}

# --- start --------------------------------------------------------------------------------

start_munged() {
    local dir=$1 i
    if munge_works; then
        log "munged is already running: leaving it to whoever started it"
        : >"$dir/run/munged.preexisting"
        return
    fi
    command -v munged >/dev/null 2>&1 || die "munged not found: run 'bash scripts/slurm_cluster.sh install'"
    ensure_munge_key
    install -d -o munge -g munge -m 0755 /run/munge
    install -d -o munge -g munge -m 0700 /var/lib/munge /var/log/munge
    chown -R munge:munge /var/lib/munge /var/log/munge
    # A munged killed earlier leaves its socket and pid file behind.
    if [ -e /run/munge/munged.pid ] && ! pid_alive /run/munge/munged.pid munged; then
        rm -f /run/munge/munged.pid /run/munge/munge.socket.2 /run/munge/munge.socket.2.lock
    fi
    log "starting munged"
    detached "$dir/log/munged.out" runuser -u munge -- munged --force || {
        echo "slurm_cluster: error: munged did not start" >&2
        log_tails "$dir/log/munged.out" /var/log/munge/munged.log
        exit 1
    }
    for ((i = 0; i < 50; i++)); do
        munge_works && break
        sleep 0.1
    done
    if ! munge_works; then
        echo "slurm_cluster: error: munged started but munge -n | unmunge fails" >&2
        log_tails "$dir/log/munged.out" /var/log/munge/munged.log
        exit 1
    fi
    cp /run/munge/munged.pid "$dir/run/munged.pid"
}

write_conf() {
    local dir=$1 node=$2 cport=$3 dport=$4 cpus hw mem mem_kv=""
    cpus=$(nproc)
    # slurmd -C prints this machine's node line as slurmd will register it; a configured
    # RealMemory above that would drain the node ("Low RealMemory").
    hw=$(slurmd -C 2>/dev/null | head -n 1 || true)
    mem=$(sed -n 's/.*RealMemory=\([0-9][0-9]*\).*/\1/p' <<<"$hw")
    [ -n "$mem" ] && mem_kv="RealMemory=$mem"
    cat >"$dir/slurm.conf" <<EOF
# Throwaway single-node cluster written by scripts/slurm_cluster.sh; use with
# SLURM_CONF=$dir/slurm.conf.
ClusterName=powder
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$cport
SlurmdPort=$dport
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
# Start jobs as soon as they are submitted or a CPU frees up (defaults wait seconds).
SchedulerParameters=batch_sched_delay=0,sched_interval=1,bf_interval=1
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/log/jobcomp.txt
ReturnToService=2
SlurmctldTimeout=10
SlurmdTimeout=10
MessageTimeout=5
InactiveLimit=0
KillWait=2
Waittime=0
MinJobAge=3600
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus $mem_kv State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
}

cmd_start() {
    local dir node cport dport base timeout conf state i
    [ "$(id -u)" = 0 ] || die "start needs root (SlurmUser=root)"
    if ! command -v slurmctld >/dev/null 2>&1 || ! command -v slurmd >/dev/null 2>&1; then
        die "slurmctld/slurmd not found: run 'bash scripts/slurm_cluster.sh install'"
    fi
    dir=$(abs_dir "$1")
    [[ "$dir" =~ ^[A-Za-z0-9_./+-]+$ ]] || die "DIR '$dir' must be a plain path (no spaces or odd characters: slurm.conf cannot quote it)"
    if pid_alive "$dir/run/slurmctld.pid" slurmctld || pid_alive "$dir/run/slurmd.pid" slurmd; then
        die "a cluster from $dir is already running: run 'bash scripts/slurm_cluster.sh stop $dir' first"
    fi
    timeout=${SLURM_CLUSTER_TIMEOUT:-60}
    node=$(hostname -s)
    [ -n "$node" ] || die "hostname -s is empty"

    if [ -n "${SLURM_CLUSTER_PORT:-}" ]; then
        cport=$SLURM_CLUSTER_PORT
        dport=$((cport + 1))
        for i in "$cport" "$dport"; do
            port_in_use "$i" && die "port $i (SLURM_CLUSTER_PORT=$SLURM_CLUSTER_PORT) is already in use on 127.0.0.1"
        done
    else
        cport=""
        for ((base = 6817; base < 6917; base += 10)); do
            if port_in_use "$base" || port_in_use "$((base + 1))"; then
                log "port $base or $((base + 1)) is already in use on 127.0.0.1: trying $((base + 10))"
                continue
            fi
            cport=$base
            dport=$((base + 1))
            break
        done
        [ -n "$cport" ] || die "no free port pair among 6817..6916 on 127.0.0.1"
    fi

    rm -rf "$dir/state" "$dir/spool" "$dir/run"
    mkdir -p "$dir/state" "$dir/spool" "$dir/run" "$dir/log"
    rm -f "$dir"/log/slurm*.log "$dir"/log/*.out "$dir/log/jobcomp.txt"
    conf=$dir/slurm.conf
    write_conf "$dir" "$node" "$cport" "$dport"
    export SLURM_CONF=$conf

    start_munged "$dir"

    # From here on, a failure stops whatever was started.
    fail() {
        echo "slurm_cluster: error: $*" >&2
        log_tails "$dir/log/slurmctld.out" "$dir/log/slurmctld.log" "$dir/log/slurmd.out" \
            "$dir/log/slurmd.log" "$dir/log/munged.out" /var/log/munge/munged.log
        cmd_stop "$dir" || true
        exit 1
    }

    log "starting slurmctld (node $node, ports $cport/$dport, $conf)"
    detached "$dir/log/slurmctld.out" slurmctld -c -f "$conf" || fail "slurmctld exited with status $? at start"
    for ((i = 0; i < timeout * 5; i++)); do
        scontrol ping 2>/dev/null | grep -q 'is UP' && break
        pid_alive "$dir/run/slurmctld.pid" slurmctld || [ "$i" -lt 10 ] ||
            fail "slurmctld is not running"
        sleep 0.2
    done
    scontrol ping 2>/dev/null | grep -q 'is UP' || fail "slurmctld did not answer scontrol ping within $timeout s"

    log "starting slurmd"
    detached "$dir/log/slurmd.out" slurmd -f "$conf" -N "$node" || fail "slurmd exited with status $? at start"
    state=""
    for ((i = 0; i < timeout * 5; i++)); do
        state=$(sinfo -h -N -n "$node" -o %T 2>/dev/null | head -n 1 || true)
        [ "$state" = idle ] && break
        sleep 0.2
    done
    [ "$state" = idle ] || fail "node $node is not idle after $timeout s (sinfo says '${state:-nothing}')"
    log "node $node is idle"
    echo "export SLURM_CONF=$conf" >&3
}

# --- stop ---------------------------------------------------------------------------------

cmd_stop() {
    local dir=$1 jobs i
    [ -d "$dir" ] || { log "nothing to stop: $dir does not exist"; return 0; }
    dir=$(cd "$dir" && pwd -P)
    if pid_alive "$dir/run/slurmctld.pid" slurmctld && [ -f "$dir/slurm.conf" ]; then
        # Cancel what is still queued or running, so no job outlives the cluster.
        jobs=$(SLURM_CONF=$dir/slurm.conf timeout 5 squeue -h -o %F 2>/dev/null | sort -u || true)
        if [ -n "$jobs" ]; then
            log "cancelling jobs: $(echo "$jobs" | tr '\n' ' ')"
            # shellcheck disable=SC2086 # one word per job id
            SLURM_CONF=$dir/slurm.conf timeout 5 scancel $jobs 2>/dev/null || true
            for ((i = 0; i < 50; i++)); do
                [ -z "$(SLURM_CONF=$dir/slurm.conf timeout 2 squeue -h 2>/dev/null || true)" ] && break
                sleep 0.1
            done
        fi
    fi
    stop_pid "$dir/run/slurmd.pid" slurmd
    stop_pid "$dir/run/slurmctld.pid" slurmctld
    if [ -e "$dir/run/munged.pid" ]; then
        stop_pid "$dir/run/munged.pid" munged
        rm -f /run/munge/munged.pid
    fi
    rm -f "$dir/run/munged.preexisting"
}

case "${1:-}" in
install) [ $# = 1 ] || usage; cmd_install ;;
start) [ $# = 2 ] || usage; cmd_start "$2" ;;
stop) [ $# = 2 ] || usage; cmd_stop "$2" ;;
*) usage ;;
esac
