#!/usr/bin/env bash
# deploy/slurm-wall.sbatch through a single-node Slurm on this machine (docs/wall.md, "Testing
# the cluster path on one machine", "Slurm"): munged, slurmctld and slurmd run in a network
# namespace pwt-<pid>-s of their own (their ports and traffic stay in it), configured from files
# in the work directory, with one node of 4 CPUs and one partition.
#
# Checks: a rank whose model is missing stops the job in the script's check, which names host,
# rank and path; the 2x2 wall (--renderer test, then --renderer model) runs as one Slurm job of
# 4 tasks started by srun --mpi=pmix, pw-client in the same namespace plays 4 paced views and
# ends it, and the stitched frames equal, byte for byte, deploy/launch-local.sh's of the same
# views.
#
# usage: slurm_test.sh SOURCE_DIR BUILD_DIR   (as root; CTest label cluster)
# The work directory BUILD_DIR/tests/cluster/slurm-<pid> is removed after a pass (kept on
# failure, or always with PW_CLUSTER_KEEP=1).
set -euo pipefail
SRC=$(realpath "$1")
BUILD=$(realpath "$2")
BIN=$BUILD/bin
WORK=$BUILD/tests/cluster/slurm-$$
NS=pwt-$$-s
NODE=pwt-node
# shellcheck source=common.sh
. "$SRC/tests/cluster/common.sh"

cleanup() {
  local rc=$?
  for p in $CUR_PID $SRV_PID; do kill "$p" 2>/dev/null || true; done
  if ip netns pids "$NS" >/dev/null 2>&1; then
    for p in $(ip netns pids "$NS"); do kill -9 "$p" 2>/dev/null || true; done
    ip netns del "$NS" 2>/dev/null || echo "slurm_test: could not remove namespace $NS" >&2
  fi
  if [ "$rc" = 0 ] && [ -z "${PW_CLUSTER_KEEP:-}" ]; then rm -rf "$WORK"; else echo "slurm_test: logs kept in $WORK" >&2; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

for b in pw-prep pw-server pw-client; do [ -x "$BIN/$b" ] || fail "$BIN/$b is not built"; done
[ "$(id -u)" = 0 ] || fail "needs root (Slurm daemons, ip netns add)"
for t in ip mpirun oiiotool munged slurmctld slurmd sbatch srun sinfo; do
  command -v "$t" >/dev/null || fail "$t is not installed (deploy/setup.sh: slurm-wlm)"
done
[ -e /usr/lib/x86_64-linux-gnu/slurm-wlm/mpi_pmix.so ] || [ -n "$(find /usr/lib* -name mpi_pmix.so 2>/dev/null | head -1)" ] ||
  fail "Slurm's pmix plugin (mpi_pmix.so) is not installed"
rm -rf "$WORK"
mkdir -p "$WORK"/{state,spool,log,munge}
chmod 700 "$WORK/munge"

# --- the Slurm "cluster" ---------------------------------------------------------------------
note "namespace $NS, munged, slurmctld, slurmd"
err=$(ip netns add "$NS" 2>&1) || fail "cannot create network namespace $NS: $err"
ip -n "$NS" link set lo up
# An address besides loopback: Slurm resolves with AI_ADDRCONFIG, which finds no IPv4 address in
# a namespace that has only lo (not even 127.0.0.1 resolves there). A veth pair inside the
# namespace carries it; nothing leaves the namespace.
ip -n "$NS" link add s0 type veth peer name s1 || fail "cannot create a veth pair in $NS"
ip -n "$NS" addr add 10.213.1.1/24 dev s0
ip -n "$NS" link set s0 up
ip -n "$NS" link set s1 up
in_ns() { bg_wait ip netns exec "$NS" "$@"; }

head -c 1024 /dev/urandom > "$WORK/munge/key"
chmod 600 "$WORK/munge/key"
cat > "$WORK/slurm.conf" << EOF
ClusterName=pwtest
SlurmctldHost=$(hostname -s)(10.213.1.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$WORK/munge/sock
CredType=cred/munge
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
MpiDefault=none
ReturnToService=2
SlurmdParameters=config_overrides
NodeName=$NODE NodeAddr=10.213.1.1 CPUs=4 State=UNKNOWN
PartitionName=wall Nodes=ALL Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE
EOF
# slurmctld runs only on the host named SlurmctldHost (this machine's name); the node is NODE.
# The container's cgroup v1 hierarchy under a tmpfs: name it, Slurm does not detect it.
printf 'CgroupPlugin=cgroup/v1\nCgroupMountpoint=/sys/fs/cgroup\nCgroupAutomount=no\n' > "$WORK/cgroup.conf"
export SLURM_CONF=$WORK/slurm.conf
in_ns munged --socket="$WORK/munge/sock" --key-file="$WORK/munge/key" --pid-file="$WORK/munge/pid" \
  --log-file="$WORK/munge/log" --seed-file="$WORK/munge/seed" --force ||
  fail "munged did not start: $(tail -3 "$WORK/munge/log" 2>/dev/null)"
in_ns slurmctld || fail "slurmctld did not start: $(tail -5 "$WORK/log/slurmctld.log")"
in_ns slurmd -N "$NODE" || fail "slurmd did not start: $(tail -5 "$WORK/log/slurmd.log")"
for _ in $(seq 30); do
  state=$(ip netns exec "$NS" timeout 5 sinfo -h -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || fail "the Slurm node is '$state', not idle: $(tail -5 "$WORK/log/slurmd.log")"

# --- model and configs -----------------------------------------------------------------------
make_model "$WORK/model"
write_config() {  # FILE [RANK2_MODEL_PATH]
  {
    printf '[wall]\nname = "slurm test wall"\ncolumns = 2\nrows = 2\ntile_width = 160\n'
    printf 'tile_height = 120\nfullscreen = false\n\n[view]\nfov_y_deg = 60.0\nnear = 0.05\n'
    printf 'far = 100.0\n\n[model]\npath = "%s"\n\n' "$WORK/model"
    printf '[client]\nview_endpoint = "tcp://127.0.0.1:5560"\n'
    printf 'stats_endpoint = "tcp://127.0.0.1:5561"\n'
    local r
    for r in 0 1 2 3; do
      printf '\n[[tile]]\nrank = %d\ncolumn = %d\nrow = %d\nhost = "%s"\n' "$r" $((r % 2)) $((r / 2)) "$NODE"
      if [ "$r" = 2 ] && [ -n "${2:-}" ]; then printf 'model_path = "%s"\n' "$2"; fi
    done
  } > "$1"
}
write_config "$WORK/wall.toml"
write_config "$WORK/missing.toml" "$WORK/no/such/model"

# The batch script as the docs show it, its #SBATCH node list overridden for one node.
SBATCH=(sbatch --wait --chdir="$SRC" --nodes=1 --ntasks=4 --ntasks-per-node=4 --nodelist="$NODE"
        --time=10 --export=ALL,PW_SERVER="$BIN/pw-server")

# --- a missing model -------------------------------------------------------------------------
note "missing model of rank 2"
if in_ns timeout 120 "${SBATCH[@]}" --output="$WORK/missing.out" "$SRC/deploy/slurm-wall.sbatch" \
  "$WORK/missing.toml" > "$WORK/missing.log" 2>&1; then
  fail "the job ran although rank 2's model is missing: $(cat "$WORK/missing.out")"
fi
grep -qF "(rank 2): model $WORK/no/such/model not found" "$WORK/missing.out" ||
  fail "the batch script did not name rank 2 and its path: $(cat "$WORK/missing.out" "$WORK/missing.log")"
grep -q "^host .* (rank 2)" "$WORK/missing.out" || fail "the batch script did not name the host"
! grep -qE "\(rank [013]\)" "$WORK/missing.out" || fail "the batch script blamed another rank: $(cat "$WORK/missing.out")"
! grep -q '"ranks"' "$WORK/missing.out" || fail "the batch script went on to start the wall"

# --- walls -----------------------------------------------------------------------------------
RENDER=(--backend cpu --visibility frustum --complete --lod 1 --budget 100000000)
FRAMES=4
run_wall() {  # NAME RENDERER
  local out=$WORK/$1
  mkdir -p "$out"
  note "wall $1: launch-local.sh reference"
  in_ns "$SRC/deploy/launch-local.sh" --wall "$WORK/wall.toml" --out "$WORK/ref-$1" \
    --frames "$FRAMES" --renderer "$2" -- "${RENDER[@]}" > "$WORK/ref-$1.log" 2>&1 ||
    fail "launch-local.sh ($1) failed: $(tail -20 "$WORK/ref-$1.log")"
  note "wall $1: sbatch deploy/slurm-wall.sbatch --renderer $2"
  ip netns exec "$NS" timeout 300 "${SBATCH[@]}" --output="$out/job.out" \
    "$SRC/deploy/slurm-wall.sbatch" "$WORK/wall.toml" --renderer "$2" "${RENDER[@]}" \
    --write-wall "$out/frames" --json > "$out/sbatch.log" 2>&1 &
  SRV_PID=$!
  in_ns "$BIN/pw-client" --config "$WORK/wall.toml" --paced --frames "$FRAMES" --quit \
    --connect-timeout 120 --stats-timeout 1 > "$out/client.log" 2>&1 ||
    fail "pw-client ($1) failed: $(tail -5 "$out/client.log"); job: $(tail -20 "$out/job.out" 2>/dev/null)"
  local rc=0
  wait "$SRV_PID" || rc=$?
  SRV_PID=""
  [ "$rc" = 0 ] || fail "the Slurm job ($1) failed ($rc): $(tail -20 "$out/job.out" "$out/sbatch.log")"
  wall_summary_ok "$1" "$out/job.out"
  same_views "$1" "$out/frames" "$WORK/ref-$1/frames" "$FRAMES"
  note "wall $1: $(tail -1 "$out/client.log")"
  note "wall $1: $FRAMES stitched views of the Slurm job equal launch-local.sh's"
}
run_wall test test
run_wall model model
note "PASS"
