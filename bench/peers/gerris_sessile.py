#!/usr/bin/env python3
"""Gerris (grid VOF, height-function curvature, contact-angle condition BcAngle) on the
sessile drops of meniscus's validation (cases sessile-30 ... sessile-150), at three grid
sizes, merged into bench/peers/results/gerris.json in meniscus's report format (the other
cases of that file, e.g. the static drop, are kept).

Gerris is installed from Debian by bench/peers/gerris.sh; nothing of Gerris is in this
repository: this script writes a Gerris parameter file (the setup of ../shared/PEERS.md), runs
`gerris2D` on it and reads its text output.

Case (our sessile-drop preset with its validation parameters): a half-disc of radius R0 = 1
on a no-slip wall that imposes theta (BcAngle T theta, BcDirichlet U 0, V 0), no gravity,
sigma = 1, equal densities rho = 1 and viscosities mu = 0.2, to t = 6 (6 reference times
max(mu R0 / sigma, sqrt(rho R0^3 / sigma)) = 1), momentum advection on. Unlike ours, the drop
is symmetric about its axis, so Gerris runs the right half only: two boxes of side 2
(x from the axis to 4 R0, y from the wall to 2 R0), symmetry on the axis, no-slip top and
right walls. Refine 4/5/6 gives R0/dx = 8/16/32 (16x16 .. 64x64 cells per box).

Measured at every output (every 0.15): the contact angle of a circle fitted (centre on the
axis) to the interface's height functions: column heights h_i = sum_j T_ij dy over the columns
whose wall cell is full (the wetted base), then, once a first circle is known, the columns where
the interface is flatter than 45 deg and the row widths w_j = sum_i T_ij dx where it is steeper;
cos(theta) = (y_wall - y_c) / R. Base width 2 sqrt(R^2 - y_c^2) and height y_c + R from the
same circle, liquid area 2 sum T dx dy. The final values are compared with the circular cap of
the same area (pi/2): R = sqrt(A / (theta - sin theta cos theta)), w = 2 R sin theta,
H = R (1 - cos theta). Left and right angles are the same (one half is run).

`--floor free-slip` drops the floor's Dirichlet velocity (Gerris's default free-slip side): the
least dissipative line, against which a drop that lifts off the wall is a numerical artefact,
not the physics (issue #4 note, session 24). Its cases go to gerris_free_slip.json (the report
matches peers by case id, and the validation cases have no-slip walls). A drop whose wall row
holds no liquid at some output has left the wall: that run is `failed` with the time.
"""
import argparse
import glob
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

from peer_report import load_report, machine, run_gerris

SIGMA, RHO, MU, R0 = 1.0, 1.0, 0.2, 1.0
END = 6.0
OUTPUT_EVERY = 0.15
BOX = 2.0
ANGLES = [30, 60, 90, 120, 150]


def case_file(theta, level, end, floor_slip="no-slip"):
    wall = "BcDirichlet U 0 BcDirichlet V 0"
    # Gerris's default box side is free slip: the no-slip floor adds the Dirichlet velocity.
    floor_bc = wall if floor_slip == "no-slip" else ""
    floor = f"bottom = Boundary {{ BcAngle T {theta} {floor_bc} }}"
    top = f"top = Boundary {{ {wall} }}"
    right = f"right = Boundary {{ {wall} }}"
    # Box 1 spans [-1, 1]^2, box 2 [1, 3] x [-1, 1]: the axis is x = -1, the wall y = -1.
    return f"""2 1 GfsSimulation GfsBox GfsGEdge {{}} {{
  Time {{ end = {end} }}
  PhysicalParams {{ L = {BOX} }}
  Refine {level}
  ProjectionParams {{ tolerance = 1e-6 }}
  ApproxProjectionParams {{ tolerance = 1e-6 }}
  VariableTracerVOFHeight T
  VariableCurvature K T
  SourceTension T {SIGMA} K
  SourceViscosity {MU}
  InitFraction T ({R0 * R0} - (x + 1.)*(x + 1.) - (y + 1.)*(y + 1.))
  OutputScalarNorm {{ istep = 1 }} unorm {{ v = Velocity }}
  OutputSimulation {{ step = {OUTPUT_EVERY} }} sim-%g.txt {{ format = text variables = T,U,V }}
}}
GfsBox {{ {floor} {top} }}
GfsBox {{ {floor} {top} {right} }}
1 2 right
"""


def read_field(path):
    """Cells of a Gerris text output: list of (x, y, T, U, V)."""
    cells, cols = [], None
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                cols = {c.split(":", 1)[1]: i for i, c in enumerate(line[1:].split()) if ":" in c}
                continue
            v = line.split()
            if cols is None or len(v) < len(cols):
                continue
            cells.append(tuple(float(v[cols[k]]) for k in ("x", "y", "T", "U", "V")))
    return cells


def fit_axis_circle(pts):
    """Least squares circle with its centre on the axis x = 0: x^2 + y^2 = 2 y yc + c.
    Returns (yc, R) or None."""
    if len(pts) < 2:
        return None
    s_hh = sum(4 * y * y for _, y in pts)
    s_h = sum(2 * y for _, y in pts)
    n = len(pts)
    b1 = sum(2 * y * (x * x + y * y) for x, y in pts)
    b2 = sum(x * x + y * y for x, y in pts)
    det = s_hh * n - s_h * s_h
    if abs(det) < 1e-300:
        return None
    yc = (b1 * n - s_h * b2) / det
    c = (s_hh * b2 - s_h * b1) / det
    r2 = c + yc * yc
    if r2 <= 0:
        return None
    return yc, math.sqrt(r2)


def shape(cells):
    """(theta deg, base width, height, area, max speed) of the drop in one output."""
    xs = sorted({c[0] for c in cells})
    ys = sorted({c[1] for c in cells})
    dx, dy = xs[1] - xs[0], ys[1] - ys[0]
    x_axis, y_wall = xs[0] - dx / 2, ys[0] - dy / 2
    t = {(round((c[0] - x_axis) / dx - 0.5), round((c[1] - y_wall) / dy - 0.5)): c[2] for c in cells}
    nx, ny = len(xs), len(ys)
    clamp = lambda v: min(1.0, max(0.0, v))
    area = 2 * sum(clamp(v) for v in t.values()) * dx * dy
    umax = max(math.hypot(c[3], c[4]) for c in cells)
    columns = []  # (x, h) of the columns whose wall cell is full
    for i in range(nx):
        if t.get((i, 0), 0.0) < 0.99:
            continue
        columns.append(((i + 0.5) * dx, sum(clamp(t.get((i, j), 0.0)) for j in range(ny)) * dy))
    rows = []  # (w, y) of the rows whose axis cell is full
    for j in range(ny):
        if t.get((0, j), 0.0) < 0.99:
            continue
        rows.append((sum(clamp(t.get((i, j), 0.0)) for i in range(nx)) * dx, (j + 0.5) * dy))
    fit = fit_axis_circle(columns)
    if fit is not None:
        yc, r = fit
        # Height functions where they are well posed: columns where the interface is flatter
        # than 45 deg, rows where it is steeper (and above the wall).
        lim = r / math.sqrt(2)
        pts = [p for p in columns if abs(p[0]) < lim] + [p for p in rows if abs(p[1] - yc) < lim]
        fit = fit_axis_circle(pts) or fit
    if fit is None:
        return None, None, None, area, umax
    yc, r = fit
    theta = math.degrees(math.acos(max(-1.0, min(1.0, -yc / r))))
    width = 2 * math.sqrt(max(0.0, r * r - yc * yc))
    return theta, width, yc + r, area, umax


def cap(theta_deg, area):
    th = math.radians(theta_deg)
    r = math.sqrt(area / (th - math.sin(th) * math.cos(th)))
    return r, 2 * r * math.sin(th), r * (1 - math.cos(th))


def run(theta, level, end, floor_slip="no-slip"):
    with tempfile.TemporaryDirectory(prefix=f"gerris-sessile-{theta}-{level}-") as d:
        return run_in(d, theta, level, end, floor_slip)


def wetted(cells):
    """Liquid fraction summed over the wall row (cells): 0 once the drop has left the wall."""
    y0 = min(c[1] for c in cells)
    return sum(min(1.0, max(0.0, c[2])) for c in cells if abs(c[1] - y0) < 1e-9)


def run_in(d, theta, level, end, floor_slip="no-slip"):
    p, wall, cpu = run_gerris(d, case_file(theta, level, end, floor_slip))
    n = 2 ** level
    dx = BOX / n
    area0 = 0.5 * math.pi * R0 * R0
    rf, wf, hf = cap(theta, area0)
    res = {
        "resolution": R0 / dx,
        "params": {"theta": theta, "level": level, "cells": 2 * n * n, "end": end, "radius": R0,
                   "floor": floor_slip,
                   "sigma": SIGMA, "density": RHO, "viscosity": MU, "half_domain": [2 * BOX, BOX]},
        "status": "completed",
        "particles": 2 * n * n,
        "wall_particles": 0,
        "steps": 0,
        "time": end,
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "metrics": [],
        "errors": {},
        "exact": {"contact_angle": float(theta), "base_width": wf, "height": hf,
                  "liquid_area": area0, "pressure_jump": SIGMA / rf},
        "measured": {},
        "angle_history": [],
    }
    outs = []
    for f in glob.glob(os.path.join(d, "sim-*.txt")):
        m = re.match(r"sim-(.*)\.txt$", os.path.basename(f))
        try:
            outs.append((float(m.group(1)), f))
        except (AttributeError, ValueError):
            pass
    outs.sort()
    last = None
    lifted = None
    for t, f in outs:
        cells = read_field(f)
        s = shape(cells)
        res["angle_history"].append([t, s[0], s[0]])
        last = (t, s)
        if lifted is None and cells and wetted(cells) < 1e-3:
            lifted = t
    steps = 0
    try:
        with open(os.path.join(d, "unorm")) as f:
            # One line per step, the first at t = 0.
            steps = max(0, sum(1 for l in f if l.strip() and not l.startswith("#")) - 1)
    except OSError:
        pass
    res["steps"] = steps
    if p.returncode != 0 or last is None or last[0] < end - 1e-6:
        res["status"] = "failed"
        res["reason"] = (f"gerris2D exit {p.returncode}, last output t = {last[0] if last else None}: "
                         + (p.stderr or p.stdout)[-300:])
        res["time"] = last[0] if last else 0.0
    theta_m, width, height, area, umax = last[1] if last else (None,) * 5
    if lifted is not None and res["status"] == "completed":
        res["status"] = "failed"
        res["reason"] = f"the drop left the wall (no liquid in the wall row) at t = {lifted}"
        theta_m = None
    if theta_m is None or any(isinstance(v, float) and math.isnan(v) for v in (width, height, area)):
        if res["status"] == "completed":
            res["status"] = "failed"
            res["reason"] = "no circle could be fitted to the final interface"
        theta_m = width = height = None
    rel = lambda a, b: None if a is None else a / b - 1.0
    errs = {
        "contact_angle": None if theta_m is None else theta_m - theta,
        "base_width": rel(width, wf),
        "height": rel(height, hf),
        "liquid_area": rel(area, area0),
    }
    res["measured"] = {"contact_angle_left": theta_m, "contact_angle_right": theta_m,
                       "base_width": width, "height": height, "liquid_area": area,
                       "max_speed": umax, "capillary_number": None if umax is None else MU * umax / SIGMA}
    res["errors"] = {"contact_angle_left": errs["contact_angle"],
                     "contact_angle_right": errs["contact_angle"],
                     "base_width": errs["base_width"], "height": errs["height"],
                     "liquid_area": errs["liquid_area"]}
    targets = {"contact_angle": 2.0, "base_width": 0.02, "height": 0.02, "liquid_area": 0.01}
    if res["status"] != "completed":
        errs = {k: None for k in errs}
    res["metrics"] = [{"key": k, "error": errs[k], "met": errs[k] is not None and abs(errs[k]) <= targets[k]}
                      for k in ("contact_angle", "base_width", "height", "liquid_area")]
    return res


def case_report(theta, runs, levels, floor_slip="no-slip"):
    cells = "/".join(f"{2 ** l}" for l in levels)
    return {
        "id": f"sessile-{theta}",
        "title": f"Sessile drop from a half-disc R0 = 1, theta = {theta} deg, no gravity, sigma = 1, "
                 f"rho = 1, mu = 0.2, t = 6, {floor_slip} wall (Gerris VOF, BcAngle; right half only)",
        "code": "gerris",
        "setup": f"gerris2D, two boxes of side 2 (half domain 4 x 2 R0), Refine {'/'.join(map(str, levels))} "
                 f"({cells} cells per box side, R0/dx = {'/'.join(str(2 ** l / BOX) for l in levels)}), "
                 f"BcAngle + {floor_slip} floor, symmetry axis, momentum advection on",
        "resolution_name": "R0/dx",
        "metrics": [
            {"key": "contact_angle", "unit": "degrees", "target": 2.0,
             "source": "#4: within 2 deg for 30..150 (worse of left and right)"},
            {"key": "base_width", "unit": "relative", "target": 0.02, "source": "#4: base width within 2 % of the cap"},
            {"key": "height", "unit": "relative", "target": 0.02, "source": "#4: height within 2 % of the cap"},
            {"key": "liquid_area", "unit": "relative", "target": 0.01, "source": "#4: area conserved within 1 %"},
        ],
        "runs": runs,
        "orders": [],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None,
                    help="results file (default bench/peers/results/gerris.json, with --floor free-slip "
                         "gerris_free_slip.json: the report matches peers by case id)")
    ap.add_argument("--floor", choices=["no-slip", "free-slip"], default="no-slip",
                    help="velocity condition of the wetted wall (no-slip matches the validation cases)")
    ap.add_argument("--angles", type=int, nargs="+", default=ANGLES)
    ap.add_argument("--levels", type=int, nargs="+", default=[4, 5, 6])
    ap.add_argument("--end", type=float, default=END)
    a = ap.parse_args()
    if a.out is None:
        name = "gerris.json" if a.floor == "no-slip" else "gerris_free_slip.json"
        a.out = os.path.join("bench/peers/results", name)
    report = load_report(a.out)
    for theta in a.angles:
        runs = []
        for lv in sorted(a.levels):
            r = run(theta, lv, a.end, a.floor)
            m = {x["key"]: x["error"] for x in r["metrics"]}
            print(f"gerris sessile {theta} deg, level {lv} (R0/dx = {r['resolution']}): {r['status']}, "
                  f"angle error {m['contact_angle']}, width {m['base_width']}, height {m['height']}, "
                  f"area {m['liquid_area']}, {r['cpu_seconds']:.1f} s CPU", file=sys.stderr)
            runs.append(r)
        c = case_report(theta, runs, sorted(a.levels), a.floor)
        report["cases"] = [x for x in report["cases"] if not (x["id"] == c["id"] and x["code"] == c["code"])]
        report["cases"].append(c)
        report["generated"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        report["machine"] = machine()
        report["version"] = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "gerris"],
                                           capture_output=True, text=True).stdout or "unknown"
        report["total_wall_seconds"] = sum(r["wall_seconds"] for x in report["cases"] for r in x["runs"])
        os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
        with open(a.out, "w") as f:
            json.dump(report, f, indent=1)
    print(f"wrote {a.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
