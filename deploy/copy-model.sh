#!/usr/bin/env bash
# Copies a model directory to each render host's local disk, to the local path the wall config
# gives for that host ([model.local] or a tile's model_path), with rsync over ssh; hosts that
# read the shared path are skipped. Verifies the copy by comparing file lists and sizes.
#
# usage: deploy/copy-model.sh --wall CFG --model SRC_DIR [--rsh CMD] [--dry-run]
#   --rsh CMD  remote shell, called as CMD HOST COMMAND like ssh (default: $PW_RSH, else
#              ssh -o BatchMode=yes); rsync runs over it (rsync -e CMD)
set -euo pipefail
cd "$(dirname "$0")/.."
WALL="" SRC="" DRY=() RSH=${PW_RSH:-}
while [ $# -gt 0 ]; do
  case "$1" in
    --wall) WALL=$2; shift 2 ;;
    --model) SRC=$2; shift 2 ;;
    --rsh) RSH=$2; shift 2 ;;
    --dry-run) DRY=(--dry-run); shift ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "copy-model: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -n "$WALL" ] && [ -d "$SRC" ] || { echo "copy-model: need --wall CFG and an existing --model DIR" >&2; exit 2; }
SERVER=${PW_BUILD:-build}/bin/pw-server
TILES_TSV=$("$SERVER" --wall "$WALL" --list-tiles)
SRC_ABS=$(realpath "$SRC")
# The remote shell as words (CMD may carry options); rsync keeps its default (ssh) without one.
RSYNC_E=()
if [ -n "$RSH" ]; then read -r -a RSH_CMD <<< "$RSH"; RSYNC_E=(-e "$RSH"); else RSH_CMD=(ssh -o BatchMode=yes); fi
fail=0
# One copy per distinct (host, path).
while IFS=$'\t' read -r host path; do
  [ "$path" = "$SRC_ABS" ] && { echo "copy-model: $host reads $path directly, skipped" >&2; continue; }
  echo "copy-model: $SRC_ABS -> $host:$path" >&2
  if [ "$host" = localhost ]; then dest=$path; ssh_cmd=(bash -c); else dest=$host:$path; ssh_cmd=("${RSH_CMD[@]}" "$host"); fi
  "${ssh_cmd[@]}" "mkdir -p '$path'" </dev/null
  if ! rsync -a --delete --partial "${RSYNC_E[@]}" "${DRY[@]}" "$SRC_ABS/" "$dest/"; then
    echo "copy-model: host $host: rsync to $path failed" >&2; fail=1; continue
  fi
  [ ${#DRY[@]} -gt 0 ] && continue
  want=$(cd "$SRC_ABS" && find . -type f -printf '%P %s\n' | sort | md5sum)
  got=$("${ssh_cmd[@]}" "cd '$path' && find . -type f -printf '%P %s\n' | sort | md5sum" </dev/null)
  if [ "$want" != "$got" ]; then echo "copy-model: host $host: $path differs from the source after copying" >&2; fail=1; fi
done < <(cut -f2,6 <<< "$TILES_TSV" | sort -u)
exit $fail
