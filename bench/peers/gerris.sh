#!/usr/bin/env bash
# Install Gerris from Debian (if missing) and run it on meniscus's validation cases; writes
# bench/peers/results/gerris.json in meniscus's report format, which
# scripts/validation-report.sh merges onto the report's plots. Needs root for apt-get.
#   bench/peers/gerris.sh                 static drop (16^2..64^2 cells) and sessile drops
#   bench/peers/gerris.sh static [LEVEL...]   the static drop only (default levels 4 5 6)
#   bench/peers/gerris.sh sessile [ARGS...]   the sessile drops only (gerris_sessile.py --help;
#                                             --floor free-slip writes gerris_free_slip.json)
# Each part replaces its own cases in gerris.json and keeps the others.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
if ! command -v gerris2D >/dev/null 2>&1; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends gerris libgfs-dev openmpi-bin
fi
out=bench/peers/results/gerris.json
part="${1:-all}"
[ $# -gt 0 ] && shift
case "$part" in
  static) nice -n 10 python3 bench/peers/gerris_static_drop.py "$out" "$@" ;;
  # The sessile script picks its file: gerris.json, or gerris_free_slip.json with --floor free-slip.
  sessile) nice -n 10 python3 bench/peers/gerris_sessile.py "$@" ;;
  all)
    nice -n 10 python3 bench/peers/gerris_static_drop.py "$out"
    nice -n 10 python3 bench/peers/gerris_sessile.py
    ;;
  *) echo "usage: $0 [static [LEVEL...] | sessile [ARGS...]]" >&2; exit 2 ;;
esac
