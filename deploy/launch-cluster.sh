#!/usr/bin/env bash
# Starts the display wall on a cluster: one pw-server rank per projector/panel, on the host the
# wall config names for that tile (rank order = config order), each rank opening its window on
# the tile's own DISPLAY (pw-server sets it from the config), with CPU binding turned off.
# Before mpirun, checks over ssh that pw-server and the model path exist on every host.
#
# usage: deploy/launch-cluster.sh --wall CFG [--rankfile FILE] [--iface IFACE] [--server PATH]
#                                 [--rsh CMD] [--no-check] [-- extra pw-server options]
#   --rankfile FILE  use your own Open MPI rankfile instead of the generated sequential hostfile
#   --iface IFACE    network interface (or CIDR subnet) for MPI and the out-of-band channel (eth1)
#   --server PATH    pw-server on the render hosts (default: the same path as here)
#   --rsh CMD        remote shell, called as CMD HOST COMMAND like ssh (default: $PW_RSH, else
#                    ssh -o BatchMode=yes); used for the checks and as mpirun's plm_rsh_agent
# Then start the client on the head node: pw-client --config CFG [--path FILE] (see docs/wall.md).
# Running as root (containers) needs OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1.
set -euo pipefail
cd "$(dirname "$0")/.."
WALL="" RANKFILE="" IFACE="" CHECK=1 RSH=${PW_RSH:-}
SERVER=$(realpath "${PW_BUILD:-build}/bin/pw-server" 2>/dev/null || echo pw-server)
EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --wall) WALL=$2; shift 2 ;;
    --rankfile) RANKFILE=$2; shift 2 ;;
    --iface) IFACE=$2; shift 2 ;;
    --server) SERVER=$2; shift 2 ;;
    --rsh) RSH=$2; shift 2 ;;
    --no-check) CHECK=0; shift ;;
    --) shift; EXTRA=("$@"); break ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "launch-cluster: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -n "$WALL" ] || { echo "launch-cluster: --wall CFG is required" >&2; exit 2; }
WALL=$(realpath "$WALL")
TILES_TSV=$("$SERVER" --wall "$WALL" --list-tiles)
# The remote shell as words (CMD may carry options); without --rsh/PW_RSH mpirun keeps its own
# default agent (ssh).
if [ -n "$RSH" ]; then read -r -a RSH_CMD <<< "$RSH"; else RSH_CMD=(ssh -o BatchMode=yes); fi
N=$(printf '%s\n' "$TILES_TSV" | wc -l)

if [ "$CHECK" = 1 ]; then
  fail=0
  while IFS=$'\t' read -r rank host display col row model; do
    if [ "$host" = localhost ] || [ "$host" = "$(hostname)" ]; then run=(bash -c); else run=("${RSH_CMD[@]}" "$host"); fi
    if ! "${run[@]}" "test -x '$SERVER'" </dev/null; then
      echo "launch-cluster: host $host (rank $rank): $SERVER not found" >&2; fail=1
    fi
    if ! "${run[@]}" "test -e '$model'" </dev/null; then
      echo "launch-cluster: host $host (rank $rank): model '$model' not found (deploy/copy-model.sh)" >&2; fail=1
    fi
    if ! "${run[@]}" "test -r '$WALL'" </dev/null; then
      echo "launch-cluster: host $host (rank $rank): wall config $WALL not readable there (copy it or use a shared path)" >&2; fail=1
    fi
  done <<< "$TILES_TSV"
  [ "$fail" = 0 ] || exit 1
fi

MAP=()
if [ -n "$RANKFILE" ]; then
  MAP=(--rankfile "$RANKFILE")
else
  HOSTFILE=$(mktemp /tmp/pw-wall-hosts.XXXXXX)
  cut -f2 <<< "$TILES_TSV" > "$HOSTFILE"   # line r = host of rank r
  MAP=(--hostfile "$HOSTFILE" --mca rmaps seq)
fi
AGENT=()
[ -n "$RSH" ] && AGENT=(--mca plm_rsh_agent "$RSH")
NET=()
[ -n "$IFACE" ] && NET=(--mca btl_tcp_if_include "$IFACE" --mca oob_tcp_if_include "$IFACE")
echo "launch-cluster: $N ranks for $WALL" >&2
exec mpirun -n "$N" "${MAP[@]}" --bind-to none "${AGENT[@]}" "${NET[@]}" -x LP_NUM_THREADS -x PATH \
  "$SERVER" --wall "$WALL" "${EXTRA[@]}"
