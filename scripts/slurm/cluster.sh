#!/usr/bin/env bash
# A throwaway single-node SLURM cluster on this machine, for the `slurm` tests.
#
#   scripts/slurm/cluster.sh start DIR   install what is missing (as root with apt), then start
#                                        munged, mariadbd, slurmdbd, slurmctld and slurmd, all
#                                        bound to 127.0.0.1, with every file under DIR
#   scripts/slurm/cluster.sh stop DIR    cancel the cluster's jobs, stop the daemons by pid
#   scripts/slurm/cluster.sh test [ARGS] start a cluster in a temporary directory, run
#                                        `pytest -m slurm ARGS` against it, stop it (always)
#
# Clients find the cluster through SLURM_CONF=DIR/slurm.conf (start prints it).
# Nothing outside DIR is written, except the Debian packages when they are missing.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
PACKAGES=(slurm-wlm munge slurmdbd mariadb-server)
# the programs the cluster runs, with the package that provides each
declare -A PROVIDER=([munged]=munge [slurmctld]=slurm-wlm [slurmd]=slurm-wlm [sbatch]=slurm-wlm
                     [sacct]=slurm-wlm [slurmdbd]=slurmdbd [mariadbd]=mariadb-server
                     [mariadb-install-db]=mariadb-server [mariadb]=mariadb-server)
DAEMONS_STOP_ORDER=(slurmd slurmctld slurmdbd mariadbd munged)

log() { echo "slurm-cluster: $*" >&2; }
die() { log "error: $*"; exit 1; }

missing_programs() {
    local p
    for p in "${!PROVIDER[@]}"; do
        command -v "$p" >/dev/null 2>&1 || PATH="$PATH:/usr/sbin:/sbin" command -v "$p" >/dev/null 2>&1 \
            || echo "$p"
    done
}

ensure_packages() {
    export PATH="$PATH:/usr/sbin:/sbin"
    local missing
    missing="$(missing_programs | sort)"
    [ -z "$missing" ] && return 0
    local pkgs
    pkgs="$(for p in $missing; do echo "${PROVIDER[$p]}"; done | sort -u | tr '\n' ' ')"
    if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
        die "missing programs: $(echo "$missing" | tr '\n' ' ')- install the Debian packages: ${pkgs}(as root: apt-get install ${PACKAGES[*]})"
    fi
    log "installing ${PACKAGES[*]} (missing: $(echo "$missing" | tr '\n' ' '))"
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${PACKAGES[@]}" >/dev/null
    missing="$(missing_programs)"
    [ -z "$missing" ] || die "still missing after apt-get install: $missing"
}

free_port() {
    python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# Start "$@" in the background with its output in DIR/NAME.out; record its pid in DIR/NAME.pid.
spawn() {
    local name="$1"; shift
    "$@" >"$DIR/$name.out" 2>&1 &
    echo $! >"$DIR/$name.pid"
}

alive() { [ -f "$DIR/$1.pid" ] && kill -0 "$(cat "$DIR/$1.pid")" 2>/dev/null; }

wait_for() {  # wait_for WHAT SECONDS COMMAND...: poll COMMAND until it succeeds
    local what="$1" seconds="$2"; shift 2
    local i
    for ((i = 0; i < seconds * 5; i++)); do
        "$@" >/dev/null 2>&1 && return 0
        sleep 0.2
    done
    log "$what did not come up within ${seconds}s; its log:"
    tail -n 30 "$DIR"/"$what".{out,log} 2>/dev/null >&2 || true
    return 1
}

start() {
    DIR="$(mkdir -p "$1" && cd "$1" && pwd)"
    ensure_packages
    local user host cpus mem_mb
    user="$(id -un)"
    host="$(hostname -s)"
    cpus="$(nproc)"
    # leave the machine some memory of its own
    mem_mb="$(awk '/MemTotal/ {printf "%d", $2 / 1024 * 0.8}' /proc/meminfo)"
    local p_db p_dbd p_ctld p_slurmd
    p_db="$(free_port)"; p_dbd="$(free_port)"; p_ctld="$(free_port)"; p_slurmd="$(free_port)"
    mkdir -p "$DIR/ctld" "$DIR/slurmd" "$DIR/munge"
    chmod 700 "$DIR/munge"

    # munge: a fresh key; the socket lives in DIR, and every SLURM daemon is told so
    dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1024 count=1 status=none
    chmod 400 "$DIR/munge/munge.key"
    spawn munged munged --foreground --force --socket="$DIR/munge/munge.sock" \
        --key-file="$DIR/munge/munge.key" --pid-file="$DIR/munge/munged.pid.internal" \
        --log-file="$DIR/munged.log" --seed-file="$DIR/munge/munged.seed"
    wait_for munged 20 test -S "$DIR/munge/munge.sock"

    # mariadb: its own data directory, TCP on 127.0.0.1 only, plus a socket for the setup below
    mariadb-install-db --no-defaults --datadir="$DIR/db" --user="$user" --skip-test-db \
        --auth-root-authentication-method=socket >"$DIR/mariadb-install.out" 2>&1 \
        || { tail -n 20 "$DIR/mariadb-install.out" >&2; die "mariadb-install-db failed"; }
    spawn mariadbd mariadbd --no-defaults --datadir="$DIR/db" --socket="$DIR/db.sock" \
        --port="$p_db" --bind-address=127.0.0.1 --user="$user" --pid-file="$DIR/db/mariadbd.pid" \
        --log-error="$DIR/mariadbd.log" --innodb-buffer-pool-size=64M --skip-log-bin
    wait_for mariadbd 60 mariadb --no-defaults --socket="$DIR/db.sock" -u root -e "SELECT 1"
    mariadb --no-defaults --socket="$DIR/db.sock" -u root -e \
        "CREATE USER 'slurm'@'127.0.0.1' IDENTIFIED BY 'slurm'; GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';"

    cat >"$DIR/slurmdbd.conf" <<EOF
AuthType=auth/munge
AuthInfo=socket=$DIR/munge/munge.sock
DbdHost=localhost
DbdAddr=127.0.0.1
DbdPort=$p_dbd
SlurmUser=$user
LogFile=$DIR/slurmdbd.log
PidFile=$DIR/slurmdbd.pid.internal
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$p_db
StorageUser=slurm
StoragePass=slurm
StorageLoc=slurm_acct_db
EOF
    chmod 600 "$DIR/slurmdbd.conf"
    # KillWait: seconds between SIGTERM and SIGKILL at a time limit; MinJobAge keeps finished
    # jobs visible to scontrol while a test inspects them.
    cat >"$DIR/slurm.conf" <<EOF
ClusterName=erci
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$p_ctld
SlurmdPort=$p_slurmd
SlurmUser=$user
AuthType=auth/munge
AuthInfo=socket=$DIR/munge/munge.sock
StateSaveLocation=$DIR/ctld
SlurmdSpoolDir=$DIR/slurmd
SlurmctldPidFile=$DIR/slurmctld.pid.internal
SlurmdPidFile=$DIR/slurmd.pid.internal
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=127.0.0.1
AccountingStoragePort=$p_dbd
# clients reach slurmdbd with this munge socket (AuthInfo covers slurmctld/slurmd only)
AccountingStoragePass=$DIR/munge/munge.sock
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
KillWait=10
MinJobAge=600
InactiveLimit=0
NodeName=erci NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=erci Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF="$DIR/slurm.conf"
    echo "$SLURM_CONF" >"$DIR/SLURM_CONF"

    spawn slurmdbd slurmdbd -D
    wait_for slurmdbd 60 sacctmgr -n list cluster
    spawn slurmctld slurmctld -D -i
    wait_for slurmctld 60 scontrol ping
    spawn slurmd slurmd -D -N erci
    wait_for slurmd 60 bash -c "sinfo -h -N -o %T | grep -qE '^(idle|mixed|allocated)'"
    log "up: SLURM_CONF=$SLURM_CONF ($cpus CPUs, ${mem_mb} MB on node erci, partition debug)"
}

stop() {
    DIR="$(cd "$1" && pwd)"
    if [ -f "$DIR/slurm.conf" ] && alive slurmctld; then
        SLURM_CONF="$DIR/slurm.conf" scancel --full --quiet --partition=debug 2>/dev/null || true
        local i
        for ((i = 0; i < 150; i++)); do
            [ -z "$(SLURM_CONF="$DIR/slurm.conf" squeue -h -o %i 2>/dev/null)" ] && break
            sleep 0.2
        done
    fi
    local name pid i
    for name in "${DAEMONS_STOP_ORDER[@]}"; do
        [ -f "$DIR/$name.pid" ] || continue
        pid="$(cat "$DIR/$name.pid")"
        if kill -0 "$pid" 2>/dev/null; then
            kill -TERM "$pid" 2>/dev/null || true
            i=0
            while kill -0 "$pid" 2>/dev/null && [ "$i" -lt 150 ]; do
                sleep 0.2
                i=$((i + 1))
            done
            if kill -0 "$pid" 2>/dev/null; then
                log "$name (pid $pid) ignored SIGTERM for 30 s: SIGKILL"
                kill -KILL "$pid" 2>/dev/null || true
            fi
        fi
        rm -f "$DIR/$name.pid"
    done
    log "stopped the daemons of $DIR"
}

CLUSTER_DIR=""
cleanup() {
    if [ -n "$CLUSTER_DIR" ]; then
        stop "$CLUSTER_DIR"
        rm -rf "$CLUSTER_DIR"
    fi
}

run_tests() {
    local status=0
    CLUSTER_DIR="$(mktemp -d /tmp/erci-slurm.XXXXXX)"
    # the cluster goes away whatever the tests do (the trap runs after this function returned)
    trap cleanup EXIT
    start "$CLUSTER_DIR"
    cd "$ROOT"
    SLURM_CONF="$CLUSTER_DIR/slurm.conf" .venv/bin/python -m pytest -q -m slurm -p no:cacheprovider "$@" \
        || status=$?
    return "$status"
}

case "${1:-}" in
    start) [ $# -eq 2 ] || die "usage: $0 start DIR"; start "$2" ;;
    stop) [ $# -eq 2 ] || die "usage: $0 stop DIR"; stop "$2" ;;
    test) shift; run_tests "$@" ;;
    *) die "usage: $0 start DIR | stop DIR | test [PYTEST ARGS]" ;;
esac
