#!/usr/bin/env bash
# The cluster path (deploy/copy-model.sh, deploy/launch-cluster.sh) on "hosts" made of network
# namespaces on this machine (docs/wall.md, "Testing the cluster path on one machine"):
#
#   pwt-<pid>-h  head: bridge pw0 10.213.0.1/24, pw-client, mpirun, the scripts
#   pwt-<pid>-a  render host: veth pw0 10.213.0.2/24, ranks 0 and 1
#   pwt-<pid>-b  render host: veth pw0 10.213.0.3/24, ranks 2 and 3
#
# The addresses exist only inside the namespaces; nothing reaches the machine's own interfaces.
# tests/cluster/netns-rsh is the remote shell of the scripts, rsync's -e and Open MPI's
# plm_rsh_agent, so mpirun starts its daemons in the namespaces, each with its own hostname.
# Host names are the namespace names; they never need to resolve: the generated hostfile only
# names hosts for the launch agent, and MPI, the out-of-band channel and ZeroMQ use the
# addresses of pw0 (--iface pw0, [client] tcp://10.213.0.1).
#
# Checks: the model copies made by copy-model.sh; the missing-model check of launch-cluster.sh
# and of pw-server, both naming host and path; a 2x2 wall with the real renderer (local copies
# per host and the shared path) and with the test renderer renders 4 frames, ends cleanly, every
# tile is lit, and the stitched frames equal, byte for byte, the same views rendered by
# deploy/launch-local.sh (one host, shared memory).
#
# usage: cluster_test.sh SOURCE_DIR BUILD_DIR   (as root; CTest label cluster)
# The work directory BUILD_DIR/tests/cluster/<pid> is removed after a pass (kept on failure, or
# always with PW_CLUSTER_KEEP=1).
set -euo pipefail
SRC=$(realpath "$1")
BUILD=$(realpath "$2")
BIN=$BUILD/bin
WORK=$BUILD/tests/cluster/$$
RSH=$SRC/tests/cluster/netns-rsh
ID=$$
HEAD=pwt-$ID-h
HOSTS=("pwt-$ID-a" "pwt-$ID-b")

# shellcheck source=common.sh
. "$SRC/tests/cluster/common.sh"

cleanup() {
  local rc=$?
  for p in $CUR_PID $SRV_PID; do kill "$p" 2>/dev/null || true; done
  for ns in "$HEAD" "${HOSTS[@]}"; do
    if ip netns pids "$ns" >/dev/null 2>&1; then
      for p in $(ip netns pids "$ns"); do kill -9 "$p" 2>/dev/null || true; done
      ip netns del "$ns" 2>/dev/null || echo "cluster_test: could not remove namespace $ns" >&2
    fi
  done
  # The job's session directories live under the namespaces' host names.
  rm -rf /tmp/ompi.pwt-"$ID"-* 2>/dev/null || true
  if [ "$rc" = 0 ] && [ -z "${PW_CLUSTER_KEEP:-}" ]; then rm -rf "$WORK"; else echo "cluster_test: logs kept in $WORK" >&2; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

for b in pw-prep pw-server pw-client; do [ -x "$BIN/$b" ] || fail "$BIN/$b is not built"; done
[ "$(id -u)" = 0 ] || fail "needs root to create network namespaces (ip netns add)"
for t in ip unshare mpirun rsync oiiotool; do
  command -v "$t" >/dev/null || fail "$t is not installed (deploy/setup.sh; rsync: apt-get install rsync)"
done
rm -rf "$WORK"
mkdir -p "$WORK"
# Namespaces left by a run that was killed outright (no trap runs on SIGKILL): its pid is gone.
for ns in $(ip netns list | awk '{print $1}' | grep -E '^pwt-[0-9]+-[a-z]$' || true); do
  p=${ns#pwt-}
  p=${p%-*}
  kill -0 "$p" 2>/dev/null || { note "removing stale namespace $ns"; ip netns del "$ns" || true; }
done

# --- the hosts -------------------------------------------------------------------------------
note "creating namespaces $HEAD ${HOSTS[*]}"
for ns in "$HEAD" "${HOSTS[@]}"; do
  err=$(ip netns add "$ns" 2>&1) || fail "cannot create network namespace $ns: $err"
  ip -n "$ns" link set lo up
done
ip -n "$HEAD" link add pw0 type bridge || fail "cannot create a bridge in $HEAD"
ip -n "$HEAD" addr add 10.213.0.1/24 dev pw0
ip -n "$HEAD" link set pw0 up
i=0
for ns in "${HOSTS[@]}"; do
  ip link add pw0 netns "$ns" type veth peer name "pwp$i" netns "$HEAD" ||
    fail "cannot create a veth link between $ns and $HEAD"
  ip -n "$HEAD" link set "pwp$i" master pw0 up
  ip -n "$ns" addr add "10.213.0.$((i + 2))/24" dev pw0
  ip -n "$ns" link set pw0 up
  i=$((i + 1))
done
# The hosts see the head's address on their link (and nothing else: no default route).
for ns in "${HOSTS[@]}"; do
  "$RSH" "$ns" "ip route get 10.213.0.1 | grep -q 'dev pw0'" || fail "$ns has no route to 10.213.0.1 on pw0"
  ! "$RSH" "$ns" "ip route get 1.1.1.1" >/dev/null 2>&1 || fail "$ns reaches beyond the test network"
done

# Runs a command in the head namespace with the test's environment.
in_head() { bg_wait ip netns exec "$HEAD" "$@"; }

# --- the model -------------------------------------------------------------------------------
make_model "$WORK/model"

# --- wall configs ----------------------------------------------------------------------------
# 2x2 tiles of 160x120; ranks 0, 1 on host a, ranks 2, 3 on host b; the client on the head.
write_config() {  # FILE MODEL_SECTION
  {
    printf '[wall]\nname = "netns test wall"\ncolumns = 2\nrows = 2\ntile_width = 160\n'
    printf 'tile_height = 120\nfullscreen = false\n\n[view]\nfov_y_deg = 60.0\nnear = 0.05\n'
    printf 'far = 100.0\n\n%s\n\n' "$2"
    printf '[client]\nview_endpoint = "tcp://10.213.0.1:5560"\n'
    printf 'stats_endpoint = "tcp://10.213.0.1:5561"\n'
    local r
    for r in 0 1 2 3; do
      printf '\n[[tile]]\nrank = %d\ncolumn = %d\nrow = %d\nhost = "%s"\n' \
        "$r" $((r % 2)) $((r / 2)) "${HOSTS[$((r / 2))]}"
    done
  } > "$1"
}
A=${HOSTS[0]} B=${HOSTS[1]}
write_config "$WORK/local.toml" "[model]
path = \"$WORK/model\"

[model.local]
$A = \"$WORK/hosts/a/var/pointwall/model\"
$B = \"$WORK/hosts/b/var/pointwall/model\""
write_config "$WORK/shared.toml" "[model]
path = \"$WORK/model\""
write_config "$WORK/missing.toml" "[model]
path = \"$WORK/model\"

[model.local]
$B = \"$WORK/hosts/b/no/such/model\""

export PW_BUILD=$BUILD LP_NUM_THREADS=${LP_NUM_THREADS:-2}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
# Between hosts the ranks talk over tcp (shared memory only within a host).
export OMPI_MCA_btl=self,vader,tcp
unset OMPI_MCA_oob_tcp_if_include OMPI_MCA_btl_tcp_if_include

# --- copy-model.sh ---------------------------------------------------------------------------
note "copy-model.sh over netns-rsh"
in_head "$SRC/deploy/copy-model.sh" --wall "$WORK/local.toml" --model "$WORK/model" --rsh "$RSH" \
  > "$WORK/copy.log" 2>&1 || fail "copy-model.sh failed: $(cat "$WORK/copy.log")"
for h in a b; do
  diff -r "$WORK/model" "$WORK/hosts/$h/var/pointwall/model" > /dev/null ||
    fail "the copy for host $h differs from the model"
done
grep -q "$A:$WORK/hosts/a/var/pointwall/model" "$WORK/copy.log" || fail "copy-model.sh did not copy to $A"
in_head "$SRC/deploy/copy-model.sh" --wall "$WORK/shared.toml" --model "$WORK/model" --rsh "$RSH" \
  > "$WORK/copy-shared.log" 2>&1 || fail "copy-model.sh (shared path) failed: $(cat "$WORK/copy-shared.log")"
for h in "$A" "$B"; do
  grep -q "copy-model: $h reads $WORK/model directly, skipped" "$WORK/copy-shared.log" ||
    fail "copy-model.sh did not skip $h on the shared path: $(cat "$WORK/copy-shared.log")"
done

# --- a model missing on one host ---------------------------------------------------------------
note "missing model on $B"
if in_head "$SRC/deploy/launch-cluster.sh" --wall "$WORK/missing.toml" --rsh "$RSH" --iface pw0 \
  > "$WORK/missing.log" 2>&1; then
  fail "launch-cluster.sh started a wall whose model is missing on $B"
fi
for r in 2 3; do
  grep -qF "launch-cluster: host $B (rank $r): model '$WORK/hosts/b/no/such/model' not found" \
    "$WORK/missing.log" || fail "launch-cluster.sh did not name host $B, rank $r: $(cat "$WORK/missing.log")"
done
! grep -q "host $A" "$WORK/missing.log" || fail "launch-cluster.sh blamed $A: $(cat "$WORK/missing.log")"
! grep -q "ranks for" "$WORK/missing.log" || fail "launch-cluster.sh went on to mpirun"
# pw-server's own start-up check, with the ranks in the namespaces (their host names).
if in_head timeout 120 "$SRC/deploy/launch-cluster.sh" --wall "$WORK/missing.toml" --rsh "$RSH" \
  --iface pw0 --no-check -- --renderer model > "$WORK/missing-server.log" 2>&1; then
  fail "pw-server started a wall whose model is missing on $B"
fi
for r in 2 3; do
  grep -qF "pw-server: rank $r: host $B: model '$WORK/hosts/b/no/such/model' not found" \
    "$WORK/missing-server.log" || fail "pw-server did not name host $B, rank $r: $(tail -20 "$WORK/missing-server.log")"
done

# --- walls -----------------------------------------------------------------------------------
RENDER=(--backend cpu --visibility frustum --complete --lod 1 --budget 100000000 --hang-timeout 60)
FRAMES=4

# The reference: deploy/launch-local.sh, four ranks in the head namespace on shared memory.
reference() {  # NAME CONFIG RENDERER
  in_head "$SRC/deploy/launch-local.sh" --wall "$2" --out "$WORK/$1" --frames "$FRAMES" \
    --renderer "$3" -- "${RENDER[@]}" > "$WORK/$1.log" 2>&1 ||
    fail "launch-local.sh ($1) failed: $(tail -20 "$WORK/$1.log")"
}

# The cluster: launch-cluster.sh from the head, ranks on the hosts, pw-client on the head.
cluster() {  # NAME CONFIG RENDERER REFERENCE
  local out=$WORK/$1
  mkdir -p "$out"
  note "wall $1: launch-cluster.sh --renderer $3"
  ip netns exec "$HEAD" timeout 300 "$SRC/deploy/launch-cluster.sh" --wall "$2" --rsh "$RSH" \
    --iface pw0 -- --renderer "$3" "${RENDER[@]}" --write-wall "$out/frames" \
    --write-tiles "$out/tiles" --json > "$out/server.log" 2>&1 &
  SRV_PID=$!
  if ! in_head "$BIN/pw-client" --config "$2" --paced --frames "$FRAMES" --quit --connect-timeout 120 \
    --stats-timeout 1 --stats-json "$out/stats.json" > "$out/client.log" 2>&1; then
    fail "pw-client ($1) failed: $(tail -5 "$out/client.log"); server: $(tail -20 "$out/server.log")"
  fi
  local rc=0
  wait "$SRV_PID" || rc=$?
  SRV_PID=""
  [ "$rc" = 0 ] || fail "launch-cluster.sh ($1) exited $rc: $(tail -20 "$out/server.log")"
  wall_summary_ok "$1" "$out/server.log"
  same_views "$1" "$out/frames" "$WORK/$4/frames" "$FRAMES"
  local r last
  for r in 0 1 2 3; do
    last=$(ls "$out/tiles"/frame_*_r$r.png 2>/dev/null | tail -1)
    [ -n "$last" ] || fail "$1: rank $r wrote no tile"
    lit "$last" || fail "$1: the last tile of rank $r is black"
  done
  note "wall $1: $(tail -1 "$out/client.log")"
  note "wall $1: $FRAMES stitched views equal launch-local.sh's, every tile lit"
}

reference ref-model "$WORK/shared.toml" model
reference ref-test "$WORK/shared.toml" test
cluster local-copies "$WORK/local.toml" model ref-model
cluster shared-path "$WORK/shared.toml" model ref-model
cluster test-renderer "$WORK/shared.toml" test ref-test
note "PASS"
