#!/usr/bin/env bash
# Browser test of the web page: builds the release binary, starts `meniscus serve` on a free
# port with a temporary data dir, runs tests/browser/page.test.mjs in headless Chromium
# (Debian's /usr/bin/chromium; install with `apt-get install -y chromium`), stops the server.
# Exits non-zero on any failure. Env: CHROMIUM (browser path), MENISCUS_SCREENSHOT (PNG path).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
jobs="${CARGO_BUILD_JOBS:-1}"

if [ ! -x "${CHROMIUM:-/usr/bin/chromium}" ]; then
  echo "browser-test: no Chromium at ${CHROMIUM:-/usr/bin/chromium} (apt-get install -y chromium)" >&2
  exit 2
fi
# scripts/test.sh has just built target/release/meniscus with `cargo test --release`; building the
# bin alone would resolve other features and rebuild half the dependency tree.
if [ -z "${MENISCUS_SKIP_BUILD:-}" ] || [ ! -x "$CARGO_TARGET_DIR/release/meniscus" ]; then
  cargo build --release -j "$jobs" --bin meniscus
fi
( cd tests/browser && { [ -d node_modules/playwright-core ] || npm ci --no-audit --no-fund; } )

data="$(mktemp -d)"
log="$data/server.log"
# A small validation report where the server looks for one (DATA_DIR/report), for the page's
# report table and plots: the static drop at three small resolutions (a few seconds).
"$CARGO_TARGET_DIR/release/meniscus" validate static-drop --resolutions 6,8,10 --quiet --out "$data/data/report" 2>"$data/validate.log" || { cat "$data/validate.log" >&2; exit 1; }
"$CARGO_TARGET_DIR/release/meniscus" serve --addr 127.0.0.1:0 --data-dir "$data/data" --workers 1 >"$log" 2>&1 &
server=$!
cleanup() {
  kill "$server" 2>/dev/null || true
  wait "$server" 2>/dev/null || true
  rm -rf "$data"
}
trap cleanup EXIT

url=""
for _ in $(seq 1 100); do
  url="$(sed -n 's/.*serving on \(http:\/\/[0-9.:]*\).*/\1/p' "$log" | head -n1)"
  [ -n "$url" ] && break
  if ! kill -0 "$server" 2>/dev/null; then
    echo "browser-test: the server exited:" >&2
    cat "$log" >&2
    exit 1
  fi
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "browser-test: the server did not start:" >&2
  cat "$log" >&2
  exit 1
fi
echo "browser-test: server at $url"
status=0
MENISCUS_URL="$url" node tests/browser/page.test.mjs || status=$?
if [ "$status" -ne 0 ]; then
  echo "browser-test: FAILED; server log:" >&2
  tail -n 50 "$log" >&2
fi
exit "$status"
