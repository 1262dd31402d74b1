#!/usr/bin/env python3
"""Gerris (grid VOF, height-function curvature) on the static drop, at three grid sizes,
written in meniscus's report format (bench/peers/results/gerris.json) so that
`meniscus validate --peer` puts it on the same plots.

Gerris is installed from Debian by bench/peers/gerris.sh; nothing of Gerris is in this
repository: this script writes a Gerris parameter file (the setup of ../shared/PEERS.md),
runs `gerris2D` on it, and reads its text output.

Case: a drop D = 0.8 in the unit box, sigma = 1, equal densities (rho = 1), La = 12000
(mu = 0.00816497), to t = 5 (about 1500 viscous times mu R / sigma), momentum
advection off (the equilibrium study of PEERS.md). Exact jump sigma / R = 2.5. Measured jump:
mean P over pure liquid cells (T >= 0.999) minus mean P over pure gas cells (T <= 0.001),
cells within 2 cells of the interface skipped; Ca = mu max|u| / sigma at the end.
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import time

from peer_report import machine, run_gerris

SIGMA, RADIUS, MU = 1.0, 0.4, 0.00816497
END = 5.0


def case_file(level, end):
    return f"""1 0 GfsSimulation GfsBox GfsGEdge {{}} {{
  Time {{ end = {end} }}
  Refine {level}
  ProjectionParams {{ tolerance = 1e-6 }}
  ApproxProjectionParams {{ tolerance = 1e-6 }}
  AdvectionParams {{ scheme = none }}
  VariableTracerVOFHeight T
  VariableCurvature K T
  SourceTension T {SIGMA} K
  SourceViscosity {MU}
  InitFraction T (-ellipse (0, 0, {RADIUS}, {RADIUS}))
  OutputScalarNorm {{ istep = 10 }} unorm {{ v = Velocity }}
  OutputSimulation {{ start = end }} end.txt {{ format = text variables = T,P,K,U,V }}
}}
GfsBox {{}}
"""


def run(level, end):
    with tempfile.TemporaryDirectory(prefix=f"gerris-static-{level}-") as d:
        return run_in(d, level, end)


def run_in(d, level, end):
    p, wall, cpu = run_gerris(d, case_file(level, end))
    n = 2 ** level
    dx = 1.0 / n
    res = {
        "resolution": RADIUS / dx,
        "params": {"cells": n * n, "level": level, "end": end, "diameter": 2 * RADIUS,
                   "sigma": SIGMA, "viscosity": MU},
        "status": "completed" if p.returncode == 0 else "failed",
        "particles": n * n,
        "wall_particles": 0,
        "steps": 0,
        "time": end,
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "metrics": [],
        "errors": {},
        "exact": {"pressure_jump": SIGMA / RADIUS},
        "measured": {},
    }
    if p.returncode != 0:
        res["reason"] = (p.stderr or p.stdout)[-400:]
        return res
    inside, outside = [], []
    with open(os.path.join(d, "end.txt")) as f:
        cols = None
        for line in f:
            if line.startswith("#"):
                # "# 1:x 2:y 3:z 4:T 5:P ..."
                cols = {c.split(":", 1)[1]: i for i, c in enumerate(line[1:].split()) if ":" in c}
                continue
            v = line.split()
            if cols is None or len(v) < len(cols):
                continue
            x, y = float(v[cols["x"]]), float(v[cols["y"]])
            t, pr = float(v[cols["T"]]), float(v[cols["P"]])
            r = math.hypot(x, y)
            if abs(r - RADIUS) < 2 * dx:
                continue
            if t >= 0.999:
                inside.append(pr)
            elif t <= 0.001:
                outside.append(pr)
    umax = 0.0
    try:
        with open(os.path.join(d, "unorm")) as f:
            last = [l for l in f if not l.startswith("#") and l.strip()][-1].split()
            # OutputScalarNorm: time first, then "first: ... second: ... infty: ..." pairs.
            if "infty:" in last:
                umax = float(last[last.index("infty:") + 1])
            else:
                umax = float(last[-1])
    except (OSError, IndexError, ValueError):
        umax = float("nan")
    jump = sum(inside) / len(inside) - sum(outside) / len(outside)
    exact = SIGMA / RADIUS
    err = jump / exact - 1.0
    ca = MU * umax / SIGMA
    res["measured"] = {"pressure_jump": jump, "max_speed": umax, "capillary_number": ca}
    res["errors"] = {"pressure_jump": err, "capillary_number": ca}
    res["metrics"] = [
        {"key": "pressure_jump", "error": err, "met": abs(err) <= 0.01},
        {"key": "capillary_number", "error": ca, "met": abs(ca) <= 1e-4},
    ]
    return res


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "bench/peers/results/gerris.json"
    levels = [int(a) for a in sys.argv[2:]] or [4, 5, 6]
    runs = []
    for lv in levels:
        r = run(lv, END)
        print(f"gerris static drop {2**lv}^2 cells (R/dx = {r['resolution']}): {r['status']}, "
              f"jump error {r['errors'].get('pressure_jump')}, {r['cpu_seconds']:.1f} s CPU",
              file=sys.stderr)
        runs.append(r)
    report = {
        "format": 1,
        "generated": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": machine(),
        "version": subprocess.run(["dpkg-query", "-W", "-f=${Version}", "gerris"],
                                  capture_output=True, text=True).stdout or "unknown",
        "quick": False,
        "threads": 1,
        "total_wall_seconds": sum(r["wall_seconds"] for r in runs),
        "cases": [{
            "id": "static-drop",
            "title": "Static drop D = 0.8 in the unit box, sigma = 1, equal densities, La = 12000, t = 5, "
                     "momentum advection off (Gerris VOF, height-function curvature)",
            "code": "gerris",
            "setup": "gerris2D, Refine 4/5/6 (16^2..64^2 cells), PEERS.md setup",
            "resolution_name": "R/dx",
            "metrics": [
                {"key": "pressure_jump", "unit": "relative", "target": 0.01,
                 "source": "#3: 1 % at R/dx = 20"},
                {"key": "capillary_number", "unit": "absolute", "target": 1e-4,
                 "source": "#3: Ca_sp < 1e-4"},
            ],
            "runs": runs,
            "orders": [],
        }],
    }
    # Keep the other cases of the file (bench/peers/gerris_sessile.py writes the sessile drops).
    try:
        with open(out) as f:
            others = [c for c in json.load(f)["cases"] if c["id"] != "static-drop"]
    except (OSError, ValueError, KeyError):
        others = []
    report["cases"] = report["cases"] + others
    report["total_wall_seconds"] = sum(r["wall_seconds"] for c in report["cases"] for r in c["runs"])
    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    with open(out, "w") as f:
        json.dump(report, f, indent=1)
    print(f"wrote {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
