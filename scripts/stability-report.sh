#!/usr/bin/env bash
# Regenerate the stability report of issue #7: docs/stability/ (report.json, report.csv,
# report.md, SVG plots) and docs/STABILITY.md. Runs every case of `meniscus validate --suite
# stiff` in-process, one at a time, niced (46 runs, about 17 CPU minutes on one core of the
# 2-core reference machine). Extra arguments go to `meniscus validate` (e.g. a case list, --note TEXT,
# or --from docs/stability/report.json to rewrite the Markdown and plots without running).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
cargo build --release --bin meniscus
# A copy: rebuilding during the run must not hit a busy binary.
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cp target/release/meniscus "$tmp/meniscus"
nice -n 10 "$tmp/meniscus" validate --suite stiff "$@" --out docs/stability --doc docs/STABILITY.md
echo "wrote docs/STABILITY.md and docs/stability/"
