# shellcheck shell=bash
# Helpers shared by the cluster tests (sourced; needs SRC, BIN and WORK set, and the caller's
# cleanup trap to kill $CUR_PID and $SRV_PID).

fail() { echo "$(basename "$0" .sh): FAIL: $*" >&2; exit 1; }
note() { echo "$(basename "$0" .sh): [$SECONDS s] $*" >&2; }

CUR_PID="" SRV_PID=""  # the callers set SRV_PID for a server they wait for
# Long commands run in the background and are waited for, so that a signal ends the test at once
# (bash runs traps only between foreground commands); returns the command's status.
bg_wait() {
  "$@" &
  CUR_PID=$!
  local rc=0
  wait "$CUR_PID" || rc=$?
  CUR_PID=""
  return "$rc"
}

# make_model DIR: a coloured scene around the origin (inside pw-client's default orbit of radius
# 3): a checkered ground, a sphere and a back wall, 24000 points written as ASCII PLY and turned
# into the model DIR by pw-prep oct-gen.
make_model() {
  awk 'BEGIN {
    srand(7); n = 24000;
    print "ply\nformat ascii 1.0\nelement vertex " n;
    print "property double x\nproperty double y\nproperty double z";
    print "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header";
    for (k = 0; k < n; k++) {
      t = k % 3;
      if (t == 0) { x = 4 * rand() - 2; z = 4 * rand() - 2; y = -1;
        d = (int(2 * x + 4) + int(2 * z + 4)) % 2; r = d ? 40 : 200; g = d ? 80 : 210; b = d ? 120 : 160 }
      else if (t == 1) { zz = 2 * rand() - 1; a = 6.2831853 * rand(); s = sqrt(1 - zz * zz);
        x = 0.9 * s * cos(a); y = 0.9 * zz; z = 0.9 * s * sin(a);
        r = int(127 * (x / 0.9 + 1)); g = int(127 * (y / 0.9 + 1)); b = int(127 * (z / 0.9 + 1)) }
      else { x = 4 * rand() - 2; y = 3 * rand() - 1; z = -2; r = 230; g = 70; b = 30 }
      printf "%.6f %.6f %.6f %d %d %d\n", x, y, z, r, g, b
    } }' > "$1.ply"
  "$BIN/pw-prep" oct-gen "$1.ply" -o "$1" --capacity 2000 > "$1.log" 2>&1 ||
    fail "pw-prep oct-gen failed: $(tail -3 "$1.log")"
}

# The stitched frames of DIR in sequence order, each run of identical files listed once.
distinct() {
  local prev="" f
  for f in "$1"/frame_*.png; do
    [ -e "$f" ] || continue
    if [ -z "$prev" ] || ! cmp -s "$prev" "$f"; then echo "$f"; fi
    prev=$f
  done
}

# A frame has lit pixels: oiiotool's maximum of the colour channels is above 0.
lit() { oiiotool "$1" --printstats 2>/dev/null | awk '/Stats Max:/ {exit !($3 + $4 + $5 > 0)}'; }

# same_views NAME DIR REFERENCE_DIR N: DIR's stitched views equal REFERENCE_DIR's, byte for byte,
# N distinct views each, none black. pw-client resends a view whose statistics are late
# (--stats-timeout) and the wall may draw a view twice under two sequence numbers, so the
# distinct views are compared in order.
same_views() {
  local -a want got
  mapfile -t want < <(distinct "$3")
  mapfile -t got < <(distinct "$2")
  [ "${#want[@]}" = "$4" ] || fail "the reference of $1 has ${#want[@]} distinct frames, expected $4"
  [ "${#got[@]}" = "$4" ] || fail "$1: ${#got[@]} distinct frames, expected $4"
  local k
  for k in "${!want[@]}"; do
    lit "${want[$k]}" || fail "$1: reference $(basename "${want[$k]}") is black"
    cmp -s "${want[$k]}" "${got[$k]}" ||
      fail "$1: view $k ($(basename "${got[$k]}")) differs from the reference ($(basename "${want[$k]}"))"
  done
}

# wall_summary_ok NAME LOG: pw-server's --json summary says 4 ranks, no coherence violations, no
# render failures.
wall_summary_ok() {
  grep -q '"ranks":4' "$2" || fail "$1: no summary of 4 ranks: $(tail -5 "$2")"
  grep -q '"coherence_violations":0' "$2" || fail "$1: coherence violations: $(tail -3 "$2")"
  grep -q '"render_failures":0' "$2" || fail "$1: render failures: $(tail -3 "$2")"
}
