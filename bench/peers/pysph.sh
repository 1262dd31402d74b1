#!/usr/bin/env bash
# Install PySPH from PyPI into bench/peers/.venv (if missing; builds its Cython extensions,
# about 3 minutes) and run its surface_tension.equilibrium_rod example on the static drop at
# three resolutions, schemes adami and morris; writes bench/peers/results/pysph.json in
# meniscus's report format, which scripts/validation-report.sh merges onto the report's plots.
# Arguments are passed to bench/peers/pysph_static_drop.py (see its --help).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
venv=bench/peers/.venv
if [ ! -x "$venv/bin/pysph" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q --upgrade pip setuptools wheel
  nice -n 10 "$venv/bin/pip" install -q pysph matplotlib h5py
fi
nice -n 10 "$venv/bin/python" bench/peers/pysph_static_drop.py --out bench/peers/results/pysph.json "$@"
