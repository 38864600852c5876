#!/usr/bin/env bash
# Create (once) the Python venv used by the cross-check scripts, and print its python.
# Usage: PY=$(bash scripts/pyenv.sh)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="${TORSE_VENV:-$here/../target/pyenv}"
stamp="$venv/.installed"
mkdir -p "$(dirname "$venv")"
# tests run in parallel: one creates the venv, the others wait for it
exec 9>"$venv.lock"
flock 9
if [ ! -f "$stamp" ] || [ "$here/requirements.txt" -nt "$stamp" ]; then
  python3 -m venv "$venv" >&2
  # `python -m pip`: a copied venv's pip script may still point at the original venv
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt" >&2
  touch "$stamp"
fi
echo "$venv/bin/python"
