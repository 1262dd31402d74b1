#!/usr/bin/env bash
# Install Gerris from Debian (if missing) and run it on the static drop at 16^2, 32^2 and 64^2
# cells; writes bench/peers/results/gerris.json in meniscus's report format, which
# scripts/validation-report.sh merges onto the report's plots. Needs root for apt-get.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
if ! command -v gerris2D >/dev/null 2>&1; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends gerris libgfs-dev openmpi-bin
fi
nice -n 10 python3 bench/peers/gerris_static_drop.py bench/peers/results/gerris.json "$@"
