#!/usr/bin/env bash
# Install (once) FreeCAD from the distribution's packages if `freecadcmd` is missing,
# and print the path of freecadcmd.
# Usage: FCC=$(bash scripts/freecad/setup.sh)
# Tests run in parallel: one installs, the others wait on the lock.
set -euo pipefail
find_fcc() {
  command -v freecadcmd 2>/dev/null || command -v FreeCADCmd 2>/dev/null || true
}
fcc="$(find_fcc)"
if [ -z "$fcc" ]; then
  lock="${TMPDIR:-/tmp}/torse-freecad-setup.lock"
  exec 9>"$lock"
  flock 9
  fcc="$(find_fcc)"
  if [ -z "$fcc" ]; then
    if ! command -v apt-get >/dev/null; then
      echo "freecadcmd is not installed and apt-get is not available: install FreeCAD (0.20 or later) by hand" >&2
      exit 2
    fi
    export DEBIAN_FRONTEND=noninteractive
    # refresh the package lists only when the package is unknown to them
    if ! apt-cache show freecad >/dev/null 2>&1; then
      apt-get update -q >&2
    fi
    apt-get install -y -q --no-install-recommends freecad >&2
    fcc="$(find_fcc)"
    if [ -z "$fcc" ]; then
      echo "apt-get installed freecad but no freecadcmd is on PATH" >&2
      exit 2
    fi
  fi
fi
echo "$fcc"
