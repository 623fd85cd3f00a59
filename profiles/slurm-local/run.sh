#!/usr/bin/env bash
# Run the reduced CI grid through a real one-node SLURM cluster on this machine, then stop it.
#   make slurm-local        (root; installs Debian's slurmctld, slurmd and munge if missing)
# The cluster lives in a temporary folder: its config, state, spool and logs. Results go to
# results/slurm-local and are checked by the same checker as CI. Opt-in, never part of make test.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
VENV=${VENV:-$ROOT/.venv}
WORK=$(mktemp -d /tmp/hexresponse-slurm.XXXXXX)
RESULTS=results/slurm-local

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurmctld slurmd slurm-client munge
fi

# munge authenticates the daemons and the clients to each other
mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
[ -s /etc/munge/munge.key ] || dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
chmod 400 /etc/munge/munge.key
munged --force --key-file=/etc/munge/munge.key --socket="$WORK/munge.socket" --pid-file="$WORK/munged.pid" \
    --log-file="$WORK/munged.log" --seed-file="$WORK/munge.seed"

HOST=$(hostname -s)
CPUS=$(nproc)
MEMORY=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 9 / 10 ))
mkdir -p "$WORK/state" "$WORK/spool"
cat > "$WORK/slurm.conf" <<CONF
ClusterName=hexresponse-local
SlurmctldHost=$HOST
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$WORK/munge.socket
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
# squeue must still see a finished job when the plugin asks (it polls every ~40 s)
MinJobAge=600
NodeName=$HOST CPUs=$CPUS RealMemory=$MEMORY State=UNKNOWN
PartitionName=local Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
# The config goes where every SLURM command looks by default: the executor plugin clears the
# SLURM_* variables inside a job, so srun there would not see SLURM_CONF. Any existing file is
# put back on exit.
mkdir -p /etc/slurm
[ -e /etc/slurm/slurm.conf ] && cp -p /etc/slurm/slurm.conf "$WORK/slurm.conf.saved"
cp "$WORK/slurm.conf" /etc/slurm/slurm.conf

stop() {
    for daemon in slurmd slurmctld munged; do
        [ -s "$WORK/$daemon.pid" ] && kill "$(cat "$WORK/$daemon.pid")" 2>/dev/null || true
    done
    if [ -e "$WORK/slurm.conf.saved" ]; then cp -p "$WORK/slurm.conf.saved" /etc/slurm/slurm.conf
    else rm -f /etc/slurm/slurm.conf; fi
}
trap stop EXIT

slurmctld -i
slurmd
for _ in $(seq 60); do
    sinfo -h -o %T 2>/dev/null | grep -q idle && break
    sleep 1
done
sinfo

# the CI config, with its results apart from CI's own
"$VENV/bin/python" - "$WORK/config.yaml" "$RESULTS" <<'PY'
import sys, yaml
config = yaml.safe_load(open("config/ci.yaml"))
config["results_dir"] = sys.argv[2]
yaml.safe_dump(config, open(sys.argv[1], "w"))
PY
start=$(date +%s)
"$VENV/bin/snakemake" --profile profiles/slurm-local --configfile "$WORK/config.yaml" --quiet rules
echo "slurm-local: the reduced grid took $(( $(date +%s) - start )) s through SLURM"
"$VENV/bin/python" -m hexresponse check-outputs --config "$WORK/config.yaml"
