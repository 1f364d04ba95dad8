#!/usr/bin/env bash
# One `hydra/launcher=slurm` sweep through a real single-node SLURM (issue #28): the report's
# run_missing sends two CI-size rows of Table 4 to SLURM as one job array, and their ledger
# records must land in <out_dir>/ledger. Debian's slurm-wlm + munge, started by hand (no
# systemd): munged, slurmctld and slurmd, each in the foreground under this script, with every
# config, key, socket, state and log file in one folder the script owns (SLURM_CONF points at
# it; nothing is written to /etc). Run from anywhere, as root:
#
#   bash tests/benchmarks/slurm_single_node.sh
#
# Prints `SKIP: <reason>` and exits 0 where the daemons cannot start (not root, no apt-get to
# install them, a container that cannot run them). Exits 1 when the sweep or a check fails.
# Environment: MEVA_SLURM_DIR (the folder; default a new mktemp -d, kept afterwards for its
# logs), PYTHON (default .venv/bin/python), MEVA_SLURM_PARALLEL (jobs at once, default 1: light
# on a shared machine; the node has every core of this machine either way).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
PYTHON="${PYTHON:-$ROOT/.venv/bin/python}"
[[ -x "$PYTHON" ]] || PYTHON="$(command -v python3)"
TABLE=table4_meva_ablation
ROWS=(vme_only no_pretrained_vae) # both `+ablation=` rows: one sweep, one SLURM job array
PARTITION=debug
PARALLEL="${MEVA_SLURM_PARALLEL:-1}"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

skip() {
    echo "SKIP: $*"
    exit 0
}
log() { echo "[slurm_single_node] $*"; }

# ---- 1. slurm-wlm and munge ----------------------------------------------------------------
[[ "$(id -u)" == 0 ]] || skip "not root: slurmd and munged need root to start"
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
    || ! command -v munged >/dev/null; then
    command -v apt-get >/dev/null || skip "slurm-wlm / munge not installed and no apt-get"
    log "installing slurm-wlm munge (apt-get)"
    if ! (export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq && apt-get install -y -qq --no-install-recommends slurm-wlm munge) \
        >/tmp/meva-slurm-apt.log 2>&1; then
        skip "apt-get install slurm-wlm munge failed (/tmp/meva-slurm-apt.log)"
    fi
fi

# ---- 2. the cluster's folder: config, munge key, state ---------------------------------------
WORK="${MEVA_SLURM_DIR:-$(mktemp -d /tmp/meva-slurm.XXXXXX)}"
mkdir -p "$WORK"/{etc,munge,state,spool,log}
chmod 0700 "$WORK" "$WORK/munge"
HOST="$(hostname -s)"
MEM_MB=$(($(awk '/^MemTotal:/ {print $2}' /proc/meminfo) / 1024 - 1024)) # a GiB for the OS
CPUS="$(getconf _NPROCESSORS_ONLN)" # not nproc: it obeys OMP_NUM_THREADS
SOCKET="$WORK/munge/munge.socket"
export SLURM_CONF="$WORK/etc/slurm.conf"
cat >"$SLURM_CONF" <<EOF
# A single-node cluster for tests/benchmarks/slurm_single_node.sh (every path under $WORK).
ClusterName=meva-ci
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCKET
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
# No cgroups, no accounting database: what a container allows. Finished jobs are listed in
# JobCompLoc and stay in scontrol for MinJobAge seconds.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$WORK/log/jobcomp.txt
MinJobAge=3600
MpiDefault=none
MailProg=/bin/true
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=$PARTITION Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 0400 "$WORK/munge/munge.key"

# ---- 3. the daemons (foreground children of this script; stopped on exit) --------------------
PIDS=()
stop_daemons() {
    local i
    for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
        kill "${PIDS[i]}" 2>/dev/null || true
        wait "${PIDS[i]}" 2>/dev/null || true
    done
    PIDS=()
}
trap stop_daemons EXIT
fail_start() {
    local what="$1" logfile="$2"
    [[ -f "$logfile" ]] && tail -n 15 "$logfile" | sed 's/^/    /'
    skip "$what did not start in this environment (log: $logfile)"
}

munged --foreground --force --socket="$SOCKET" --key-file="$WORK/munge/munge.key" \
    --pid-file="$WORK/munge/munged.pid" --seed-file="$WORK/munge/munged.seed" \
    --log-file="$WORK/log/munged.log" >>"$WORK/log/munged.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 50); do [[ -S "$SOCKET" ]] && break; sleep 0.2; done
munge -n -S "$SOCKET" 2>/dev/null | unmunge -S "$SOCKET" >/dev/null 2>&1 \
    || fail_start munged "$WORK/log/munged.log"

slurmctld -D -f "$SLURM_CONF" >>"$WORK/log/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D -f "$SLURM_CONF" -N "$HOST" >>"$WORK/log/slurmd.out" 2>&1 &
PIDS+=($!)
state=""
for _ in $(seq 60); do
    state="$(sinfo -h -n "$HOST" -o %t 2>/dev/null | head -n 1 || true)"
    [[ "$state" == idle ]] && break
    kill -0 "${PIDS[1]}" 2>/dev/null || fail_start slurmctld "$WORK/log/slurmctld.log"
    kill -0 "${PIDS[2]}" 2>/dev/null || fail_start slurmd "$WORK/log/slurmd.log"
    sleep 1
done
[[ "$state" == idle ]] || fail_start "slurmd (node state '${state:-none}')" "$WORK/log/slurmd.log"
log "cluster up in $WORK: $(sinfo -h -o '%P %D node(s) %c CPUs %m MB %t')"

# ---- 4. the sweep: the report's run_missing, through hydra/launcher=slurm --------------------
OUT="$WORK/reports"
RUNROOT="$WORK/root" # run store, cache and Hydra/submitit folders of the jobs
rows_csv="$(IFS=,; echo "${ROWS[*]}")"
cmd=("$PYTHON" src/report.py run_missing=true experiment=ci trainer=ci "tables=$TABLE"
    figures=none claims=none "rows=$rows_csv" "out_dir=$OUT" "paths.root_dir=$RUNROOT"
    hydra/launcher=slurm "hydra.launcher.partition=$PARTITION" hydra.launcher.gpus_per_node=null
    hydra.launcher.cpus_per_task=1 hydra.launcher.mem_gb=2 hydra.launcher.timeout_min=30
    "hydra.launcher.array_parallelism=$PARALLEL")
log "running: ${cmd[*]#"$PYTHON"}"
started=$(date +%s.%N)
set +e
# submitit polls sacct, which has no accounting database here: it then reads the jobs' result
# files instead. Its warnings stay in report.log, off the console.
(cd "$ROOT" && "${cmd[@]}") 2>&1 | tee "$WORK/log/report.log" \
    | grep -v -e 'sacct' -e 'accounting storage is disabled'
status=${PIPESTATUS[0]}
set -e
polls="$(grep -c 'Bypassing sacct error' "$WORK/log/report.log" || true)"
log "$polls sacct warning line(s) (no accounting database) left out above: $WORK/log/report.log"
wall=$(awk -v a="$started" -v b="$(date +%s.%N)" 'BEGIN {printf "%.1f", b - a}')
log "report exited with $status after $wall s"

# ---- 5. the checks: ledger records of both rows, written by SLURM jobs ----------------------
set +e
"$PYTHON" - "$OUT" "$RUNROOT" "$WORK/log/jobcomp.txt" "$TABLE" "$wall" "${ROWS[@]}" <<'EOF'
"""Each row done, its eval key in the ledger, every record written inside a SLURM job."""
import csv
import json
import re
import sys
from pathlib import Path

out, runroot, jobcomp, table, wall, *rows = sys.argv[1:]
problems = []
lines = list(csv.DictReader((Path(out) / f"{table}.csv").open()))
records = sorted(Path(out, "ledger").glob("*/*/*.json"))
print(f"ledger {Path(out, 'ledger')}: {len(records)} record(s)")
recorded = {}
for path in records:
    record = json.loads(path.read_text())
    if (record["stage"], record["key"]) != path.parts[-3:-1]:
        problems.append(f"{path}: stage/key {record['stage']}/{record['key']} != its folder")
    recorded[record["key"]] = record
    prov = record["provenance"]
    print(f"  {record['stage']:<5} {record['key']}  {path.name}  "
          f"({prov.get('wall_time_s', 0):.1f} s, {prov.get('threads')} torch thread(s))")
for row in rows:
    cells = [c for c in lines if c["row_id"] == row]
    keys = {k for c in cells for k in c["keys"].split(";") if k}
    if not cells or {c["status"] for c in cells} != {"done"}:
        problems.append(f"row {row}: status {sorted({c['status'] for c in cells})}, not done")
    for key in keys:
        if key not in recorded:
            problems.append(f"row {row}: eval {key} has no ledger record")
    print(f"row {row}: {sorted({c['status'] for c in cells})} eval {', '.join(sorted(keys))}")
# The submitit folders: one per array task, named by its SLURM job id; the log of each names
# the job environment it ran in and the ledger records its run wrote.
logs = sorted(Path(runroot).glob("outputs/*_multirun/*/.submitit/*/*_log.out"))
in_jobs = set()
for path in logs:
    text = "".join(p.read_text(errors="replace") for p in sorted(path.parent.glob("*_log.*")))
    env = re.search(r"JobEnvironment\(job_id=([^,]+), hostname=([^,]+)", text)
    keys = re.findall(r"(\w+) (\w+-[0-9a-f]+) recorded in the ledger", text)
    in_jobs.update(key for _, key in keys)
    job = env.group(1) if env else "?"
    print(f"SLURM job {job} on {env.group(2) if env else '?'}: recorded "
          f"{', '.join(f'{s} {k}' for s, k in keys) or 'nothing'}")
for script in sorted(Path(runroot).glob("outputs/*_multirun/*/.submitit/*/*_submission.sh")):
    text = script.read_text()
    opts = re.findall(r"^#SBATCH --((?:array|cpus-per-task|mem|partition|time)=\S+)", text, re.M)
    setup = [ln for ln in text.splitlines() if ln.startswith("export OMP_NUM_THREADS")]
    print(f"sbatch {script.name}: {' '.join(opts)}; setup: {'; '.join(setup) or 'none'}")
if not logs:
    problems.append(f"no submitit job logs under {runroot}/outputs: did the jobs go to SLURM?")
for key in sorted(set(recorded) - in_jobs):
    problems.append(f"ledger record {key} not written by a SLURM job's run")
done = [ln for ln in Path(jobcomp).read_text().splitlines()] if Path(jobcomp).exists() else []
for line in done:
    fields = dict(f.split("=", 1) for f in line.split() if "=" in f)
    print(f"slurmctld jobcomp: {fields.get('ArrayJobId')}_{fields.get('ArrayTaskId')} "
          f"(JobId={fields.get('JobId')}) {fields.get('Name')} {fields.get('JobState')} on "
          f"{fields.get('NodeList')} {fields.get('Tres')} "
          f"{fields.get('StartTime')} → {fields.get('EndTime')}")
if sum("JobState=COMPLETED" in line for line in done) < len(rows):
    problems.append(f"{jobcomp}: fewer than {len(rows)} COMPLETED jobs")
print(f"report wall time {wall} s (cluster already up)")
for problem in problems:
    print(f"FAIL: {problem}")
sys.exit(1 if problems else 0)
EOF
checked=$?
set -e
stop_daemons
log "daemons stopped; files kept in $WORK"
if [[ $status -ne 0 || $checked -ne 0 ]]; then
    echo "FAILED (report exit $status, checks exit $checked)"
    exit 1
fi
echo "OK: ${#ROWS[@]} rows of $TABLE ran as SLURM jobs and recorded themselves in $OUT/ledger"
