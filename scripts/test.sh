#!/usr/bin/env bash
# The test command of the README: every Rust test (one integration binary, release mode for the
# numerical cases), then the browser test of the web page when its tooling is present.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release
if [ -x scripts/browser-test.sh ]; then
  MENISCUS_SKIP_BUILD=1 scripts/browser-test.sh
fi
