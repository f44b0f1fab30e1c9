#!/usr/bin/env bash
# clang-tidy (the checks in .clang-tidy) on the C++ files changed against a base revision
# (default: origin/main if it exists, else HEAD~1), using build/compile_commands.json.
# usage: deploy/tidy.sh [BASE]
set -euo pipefail
cd "$(dirname "$0")/.."
BASE=${1:-$(git rev-parse -q --verify origin/main || git rev-parse HEAD~1)}
[ -f build/compile_commands.json ] || { echo "tidy: configure build/ first (deploy/test.sh or cmake -B build)" >&2; exit 2; }
mapfile -t files < <(git diff --name-only --diff-filter=d "$BASE" -- '*.cpp' | grep -v '^tests/fuzz/' || true)
[ ${#files[@]} -gt 0 ] || { echo "tidy: no changed .cpp files since $BASE"; exit 0; }
echo "tidy: ${#files[@]} files changed since $BASE"
# The build is configured for g++; clang-tidy ignores its GCC-only warning flags.
clang-tidy -p build --quiet --extra-arg=-Wno-unknown-warning-option "${files[@]}"
