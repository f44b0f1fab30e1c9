#!/usr/bin/env bash
# Registration benchmark (docs/benchmarks-registration.md): rtpi-register with default options on
# simulated pairs (office, corridor, outdoor site) and the ../shared/data bunny scans, against a
# baseline pw-prep in the same run. The baseline is built from `main` in a temporary git worktree
# (its own build folder), unless `--baseline PATH` names a pw-prep binary.
# Environment: PW_BUILD (default build; needs its bin/pw-prep), PW_BENCH_DIR (scratch).
# Usage: tests/bench/registration_bench.sh [--baseline PATH [--label NAME]]
# (--label names the baseline in the table, e.g. main for a pw-prep built from main elsewhere.)
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
PREP=$BUILD/bin/pw-prep
WORK=${PW_BENCH_DIR:-$BUILD/registration-bench}
BASE=""
LABEL=main
LABEL_SET=0
while [ $# -gt 0 ]; do
  case "$1" in
    --baseline) BASE=$2; [ "$LABEL_SET" = 1 ] || LABEL=baseline; shift 2 ;;
    --label) LABEL=$2; LABEL_SET=1; shift 2 ;;
    *) echo "registration_bench.sh: unknown argument $1" >&2; exit 1 ;;
  esac
done
[ -x "$PREP" ] || { echo "registration_bench.sh: build pw-prep first ($PREP)" >&2; exit 1; }
mkdir -p "$WORK"
if [ -z "$BASE" ]; then
  TREE=$(mktemp -d)/main
  trap 'git worktree remove --force "$TREE" >/dev/null 2>&1 || true' EXIT
  git worktree add --detach "$TREE" main >/dev/null
  echo "registration_bench.sh: building main's pw-prep in $TREE/build" >&2
  cmake -S "$TREE" -B "$TREE/build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$TREE/build" -j2 --target pw-prep >/dev/null
  BASE=$TREE/build/bin/pw-prep
fi
python3 tests/bench/registration_bench.py --prep "$PREP" --baseline "$BASE" \
  --baseline-label "$LABEL" --work "$WORK" --out docs/benchmarks-registration.md
