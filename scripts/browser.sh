#!/usr/bin/env bash
# Headless Chromium for the report checks: installs Debian's `chromium` once, then
# either prints the browser's path (no arguments) or renders a page.
# Usage: bash scripts/browser.sh                       -> prints the chromium binary
#        bash scripts/browser.sh screenshot PAGE OUT.png [WIDTH,HEIGHT]
#        bash scripts/browser.sh dump-dom PAGE          -> the DOM after scripts ran, on stdout
# PAGE is a local file path. Tests run in parallel: the install is guarded by flock.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
lockdir="$here/../target"
mkdir -p "$lockdir"
find_browser() {
  for b in chromium chromium-browser; do
    if command -v "$b" >/dev/null 2>&1; then command -v "$b"; return 0; fi
  done
  return 1
}
if ! browser="$(find_browser)"; then
  exec 8>"$lockdir/browser.lock"
  flock 8
  if ! browser="$(find_browser)"; then
    export DEBIAN_FRONTEND=noninteractive
    # the package lists may be stale or missing in a fresh image
    # another install may hold dpkg's lock: wait for it rather than fail
    apt_get() { apt-get -o DPkg::Lock::Timeout=1200 "$@"; }
    apt_get install -y --no-install-recommends chromium fonts-dejavu-core >&2 \
      || { apt_get update >&2 && apt_get install -y --no-install-recommends chromium fonts-dejavu-core >&2; }
    browser="$(find_browser)"
  fi
  flock -u 8
fi
if [ $# -eq 0 ]; then
  echo "$browser"
  exit 0
fi
mode="$1"; page="$(realpath "$2")"
profile="$(mktemp -d)"
trap 'rm -rf "$profile"' EXIT
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
  --disable-background-networking --disable-component-update --disable-sync
  --disable-dev-shm-usage --hide-scrollbars --force-device-scale-factor=1 --user-data-dir="$profile")
case "$mode" in
  screenshot)
    out="$(realpath -m "$3")"; size="${4:-1400,3000}"
    # chromium writes its messages to stderr; keep them for a failing test
    "$browser" "${flags[@]}" --window-size="$size" --screenshot="$out" "file://$page" >&2
    [ -s "$out" ] || { echo "chromium wrote no screenshot to $out" >&2; exit 1; }
    ;;
  dump-dom)
    "$browser" "${flags[@]}" --window-size="${3:-1400,1000}" --virtual-time-budget=2000 --dump-dom "file://$page"
    ;;
  *)
    echo "unknown mode $mode (screenshot | dump-dom)" >&2; exit 2 ;;
esac
