#!/usr/bin/env bash
# Installs the npm packages of the interop tests into a folder of the build tree (never the
# source tree): potree-core and three for the Potree page, copc (and the laz-perf it decodes
# with) for the COPC and LAZ readers. The product needs none of them.
#   tests/interop/npm_install.sh BUILD/interop
# Idempotent: returns at once when the pinned versions are installed.
set -euo pipefail
dest=${1:?usage: npm_install.sh DEST}
PACKAGES=(potree-core@2.0.15 three@0.187.0 copc@0.0.8 laz-perf@0.0.7)
mkdir -p "$dest"
# The interop tests run in parallel and share this folder: one npm install at a time.
exec 9>"$dest/.install.lock"
flock 9
stamp="$dest/installed.txt"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "${PACKAGES[*]}" ] && [ -d "$dest/node_modules" ]; then
  exit 0
fi
command -v npm >/dev/null || { echo "npm_install.sh: npm not found (deploy/setup.sh installs it)" >&2; exit 1; }
[ -f "$dest/package.json" ] || echo '{"name": "pointwall-interop-tests", "private": true}' > "$dest/package.json"
npm install --prefix "$dest" --no-audit --no-fund --no-save --loglevel=error "${PACKAGES[@]}"
echo "${PACKAGES[*]}" > "$stamp"
