#!/usr/bin/env bash
# Regenerate the validation report: docs/validation/ (report.json, report.csv, report.md, SVG
# plots) and docs/VALIDATION.md. Runs every validation case in-process at its resolutions (the
# full list takes about 130 minutes on one core; pass --quick for the small list, a few minutes),
# niced, one case at a time, and merges the peer codes' results found in
# bench/peers/results/*.json (written by bench/peers/*.sh) onto the same plots.
# Extra arguments go to `meniscus validate` (e.g. --quick, a case list, --note TEXT).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
cargo build --release --bin meniscus
# A copy: rebuilding during the run must not hit a busy binary.
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cp target/release/meniscus "$tmp/meniscus"
peers=()
for f in bench/peers/results/*.json; do
  [ -f "$f" ] && peers+=(--peer "$f")
done
nice -n 10 "$tmp/meniscus" validate "$@" "${peers[@]}" --out docs/validation --doc docs/VALIDATION.md
echo "wrote docs/VALIDATION.md and docs/validation/"
