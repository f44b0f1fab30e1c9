#!/usr/bin/env bash
# Runs a display wall on this machine: one local MPI rank per tile (offscreen EGL tiles, no
# window system needed) and a headless pw-client playing a camera path or an orbit.
#
# usage: deploy/launch-local.sh [--wall CFG] [--out DIR] [--frames N] [--path FILE]
#                               [--renderer model|test] [--tiles] [-- extra pw-server options]
# Defaults: config/walls/local-2x2.toml, out/wall, 60 frames paced by the wall, renderer
# "model" when the config's model exists, else the synthetic test scene.
# Writes DIR/frames/frame_<seq>.png (stitched canvas), DIR/stats.json and DIR/stats.csv
# (pw-client), DIR/server.log; with --tiles also DIR/tiles/frame_<seq>_r<rank>.png.
set -euo pipefail
cd "$(dirname "$0")/.."
WALL=config/walls/local-2x2.toml OUT=out/wall FRAMES=60 PATHFILE="" RENDERER="" TILES=0
BUILD=${PW_BUILD:-build}
EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --wall) WALL=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --frames) FRAMES=$2; shift 2 ;;
    --path) PATHFILE=$2; shift 2 ;;
    --renderer) RENDERER=$2; shift 2 ;;
    --tiles) TILES=1; shift ;;
    --) shift; EXTRA=("$@"); break ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "launch-local: unknown option $1" >&2; exit 2 ;;
  esac
done
SERVER=$BUILD/bin/pw-server CLIENT=$BUILD/bin/pw-client
for b in "$SERVER" "$CLIENT"; do
  [ -x "$b" ] || { echo "launch-local: $b not built (cmake --build $BUILD)" >&2; exit 1; }
done
TILES_TSV=$("$SERVER" --wall "$WALL" --list-tiles)  # validates the config too
N=$(printf '%s\n' "$TILES_TSV" | wc -l)
MODEL=$(printf '%s\n' "$TILES_TSV" | head -1 | cut -f6)
if [ -z "$RENDERER" ]; then
  if [ -n "$MODEL" ] && [ -e "$MODEL" ]; then RENDERER=model; else RENDERER=test; fi
fi
CHECK=()
[ "$RENDERER" = test ] && CHECK=(--no-model-check)
mkdir -p "$OUT"
rm -rf "$OUT/frames" "$OUT/tiles"
WRITE=(--write-wall "$OUT/frames")
[ "$TILES" = 1 ] && WRITE+=(--write-tiles "$OUT/tiles")

export EGL_PLATFORM=surfaceless LP_NUM_THREADS=${LP_NUM_THREADS:-1}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
echo "launch-local: $N ranks on $WALL, renderer $RENDERER, $FRAMES frames -> $OUT" >&2
mpirun -n "$N" --oversubscribe --bind-to none --mca btl self,vader --mca oob_tcp_if_include lo \
  "$SERVER" --wall "$WALL" --renderer "$RENDERER" "${CHECK[@]}" "${WRITE[@]}" --json \
  "${EXTRA[@]}" > "$OUT/server.log" 2>&1 &
SERVER_PID=$!
trap 'kill $SERVER_PID 2>/dev/null || true' EXIT
CLIENT_ARGS=(--config "$WALL" --paced --frames "$FRAMES" --quit --stats-json "$OUT/stats.json"
             --stats-csv "$OUT/stats.csv" --connect-timeout 120)
[ -n "$PATHFILE" ] && CLIENT_ARGS+=(--path "$PATHFILE")
if ! "$CLIENT" "${CLIENT_ARGS[@]}"; then
  echo "launch-local: client failed; server log:" >&2
  tail -20 "$OUT/server.log" >&2
  exit 1
fi
if ! wait $SERVER_PID; then
  echo "launch-local: pw-server failed; see $OUT/server.log" >&2
  tail -20 "$OUT/server.log" >&2
  exit 1
fi
trap - EXIT
tail -1 "$OUT/server.log" >&2
echo "launch-local: $(ls "$OUT/frames" | wc -l) stitched frames in $OUT/frames" >&2
