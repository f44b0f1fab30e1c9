#!/usr/bin/env bash
# `cmake --install` into a temporary prefix, then: the installed tools run (--version), the image
# module, configs and docs are in place, and a project outside pointwall builds against the
# installed CMake package and uses it (tests/install/consumer).
# Usage: install_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix

cmake --install "$build" --prefix "$prefix" >"$work/install.log"
for t in pw-prep pw-server pw-client; do
  v=$("$prefix/bin/$t" --version)
  [[ $v == "$t "* ]] || { echo "install_test: $t --version printed '$v'"; exit 1; }
done
test -f "$prefix/lib/libpw_image_oiio.so" || { echo "install_test: image module not installed"; exit 1; }
test -f "$prefix/share/pointwall/config/scenes/office.toml" || { echo "install_test: configs not installed"; exit 1; }
test -f "$prefix/share/doc/pointwall/formats/model.md" || { echo "install_test: docs not installed"; exit 1; }

version=$(sed -n 's/^CMAKE_PROJECT_VERSION:STATIC=//p' "$build/CMakeCache.txt")
[ -n "$version" ] || { echo "install_test: no CMAKE_PROJECT_VERSION in $build/CMakeCache.txt"; exit 1; }
cmake -S "$src/tests/install/consumer" -B "$work/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" -DPW_EXPECTED_VERSION="$version" >"$work/consumer-configure.log" 2>&1 ||
  { cat "$work/consumer-configure.log"; echo "install_test: the consumer does not configure"; exit 1; }
cmake --build "$work/consumer" >"$work/consumer-build.log" 2>&1 ||
  { tail -40 "$work/consumer-build.log"; echo "install_test: the consumer does not build"; exit 1; }
# The consumer must have used the installed headers, not the source tree's.
if grep -q -- "-I$src/common" "$work/consumer/compile_commands.json" 2>/dev/null ||
   grep -rq "$src/common" "$work/consumer/build.ninja"; then
  echo "install_test: the consumer was compiled against the source tree"; exit 1
fi
mkdir -p "$work/run"
out=$("$work/consumer/consumer" "$work/run")
echo "$out"
grep -qx "points 2000" <<<"$out" || { echo "install_test: the consumer's model has the wrong point count"; exit 1; }
grep -qx "forward pixel 128.0 128.0" <<<"$out" || { echo "install_test: wrong projection"; exit 1; }
grep -qx "orbit x 2.0" <<<"$out" || { echo "install_test: wrong orbit"; exit 1; }
echo "install_test: ok"
