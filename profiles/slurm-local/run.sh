#!/usr/bin/env bash
# Run a grid, or a slice of one, through a real one-node SLURM cluster on this machine, then stop it.
#   make slurm-local        (root; installs Debian's slurmctld, slurmd and munge if missing)
#   bash profiles/slurm-local/run.sh [CONFIG [TARGET...]]
# Without arguments: the reduced CI grid, checked by the same checker as CI. With a config and
# targets (paths under that config's results, e.g. chains/<packing>/pilot0.nc): those jobs and
# what they need, as the cluster would run them. The cluster lives in a temporary folder: its
# config, state, spool and logs. Results go to results/slurm-local/<config name>. Opt-in,
# never part of make test.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
VENV=${VENV:-$ROOT/.venv}
WORK=$(mktemp -d /tmp/hexresponse-slurm.XXXXXX)
CONFIG=${1:-config/ci.yaml}
shift $(( $# > 0 ? 1 : 0 ))
RESULTS=results/slurm-local/$(basename "$CONFIG" .yaml)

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

# the config, with its results apart from its own grid's
"$VENV/bin/python" - "$CONFIG" "$WORK/config.yaml" "$RESULTS" <<'PY'
import sys, yaml
config = yaml.safe_load(open(sys.argv[1]))
config["results_dir"] = sys.argv[3]
yaml.safe_dump(config, open(sys.argv[2], "w"))
PY
targets=()
for target in "$@"; do targets+=("$RESULTS/$target"); done
start=$(date +%s)
"$VENV/bin/snakemake" "${targets[@]}" --profile profiles/slurm-local --configfile "$WORK/config.yaml" --quiet rules
echo "slurm-local: $CONFIG ${*:-(the whole grid)} took $(( $(date +%s) - start )) s through SLURM"
if [ $# -eq 0 ]; then
    "$VENV/bin/python" -m hexresponse check-outputs --config "$WORK/config.yaml"
fi
