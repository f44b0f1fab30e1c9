#!/usr/bin/env bash
# Formats the tree with the repository's .clang-format (--check: only report, non-zero when a file
# differs; the test command runs that).
# usage: deploy/format.sh [--check]
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cpp' '*.h')
if [ "${1:-}" = --check ]; then
  clang-format --dry-run -Werror "${files[@]}"
  echo "format: ${#files[@]} files follow .clang-format"
else
  clang-format -i "${files[@]}"
fi
