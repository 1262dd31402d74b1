#!/usr/bin/env python3
"""Linear stability of one Meniscus step on a jittered cloud (issue #3 / #7 study).

Rebuilds, in numpy/scipy, the step map of a quiescent single-density fluid in a walled box:
the filtered viscous rows (METHOD.md 3: the augmented least-squares fit solved for v*), then
the compatible projection D S G p = D v*/dt with n . G p = 0 on the walls, and the correction
v = S (v* - dt G p). Its largest eigenvalues (scipy ARPACK) say whether a particle-scale mode
grows from step to step whatever dt. With --tau the velocity part is projected with the
stabilised operator (1 - tau) D S G + tau L_c, L_c the compact LS Laplacian, as the engine's
`scheme.pressure_stabilisation` does (src/engine/pressure/mod.rs).

Usage (the cloud is the engine's own, read from the first frame of a run):
    meniscus preset static-drop --set resolution=20 > s.json
    meniscus run s.json --out o --quiet
    python3 bench/studies/projection_spectrum.py s.json o --tau 0 0.001 0.01

Measured 2026-12-14 (R/dx 20, jitter 0.2, seed 0, dt = 2.64e-4 s): tau 0 -> |lambda| 1.142 at
(0.787, 0.663), the spot where the engine's run grew 1.13-1.14 per step; tau 1e-3 and 1e-2 ->
0.9999. Needs numpy and scipy; ~50 s per tau for 6 600 particles on this machine.
"""
import argparse
import json
import re

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from scipy.spatial import cKDTree

KERNEL_ALPHA = 6.25  # src/engine/least_squares.rs


def points_of(vtu):
    text = open(vtu).read()
    m = re.search(r"<Points>\s*<DataArray[^>]*>([^<]*)<", text)
    return np.array(m.group(1).split(), float).reshape(-1, 3)[:, :2]


def basis(d):
    x, y = d[:, 0], d[:, 1]
    return np.c_[np.ones_like(x), x, y, 0.5 * x * x, x * y, 0.5 * y * y]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("run_dir")
    ap.add_argument("--tau", type=float, nargs="+", default=[0.0, 0.01])
    ap.add_argument("--modes", type=int, default=4)
    a = ap.parse_args()
    scene = json.load(open(a.scene))
    dx = scene["spacing"]
    h = scene["smoothing_factor"] * dx
    rhos = {p["density"] for p in scene["phases"]}
    mus = {p["viscosity"] for p in scene["phases"]}
    if len(rhos) != 1 or len(mus) != 1:
        raise SystemExit("one density and one viscosity only (the linear model has no interface)")
    nu = mus.pop() / rhos.pop()
    rows = open(f"{a.run_dir}/diagnostics.csv").read().splitlines()
    head = rows[0].split(",")
    dt = float(rows[2].split(",")[head.index("dt")])
    lo, hi = scene["domain"]["min"], scene["domain"]["max"]
    fluid = points_of(f"{a.run_dir}/frames/frame_00000.vtu")
    sx = np.arange(lo[0], hi[0] + 1e-9 * dx, dx)
    sy = np.arange(lo[1], hi[1] + 1e-9 * dx, dx)
    walls = np.unique(
        np.vstack([np.c_[sx, 0 * sx + lo[1]], np.c_[sx, 0 * sx + hi[1]],
                   np.c_[0 * sy + lo[0], sy], np.c_[0 * sy + hi[0], sy]]).round(12), axis=0)
    nw = len(walls)
    x = np.vstack([walls, fluid])
    n = len(x)
    normals = np.zeros((nw, 2))
    for k, (px, py) in enumerate(walls):
        v = np.array([float(px >= hi[0] - 1e-9) - float(px <= lo[0] + 1e-9),
                      float(py >= hi[1] - 1e-9) - float(py <= lo[1] + 1e-9)])
        normals[k] = v / np.linalg.norm(v)
    tree = cKDTree(x)
    nbrs = tree.query_ball_point(x, h)
    c = -dt * nu
    fr, fc, fv, gam = [], [], [], np.zeros(n)
    gr, gc, gx, gy, gl = [], [], [], [], []
    for i in range(n):
        js = np.array(nbrs[i])
        d = (x[js] - x[i]) / h
        w = np.exp(-KERNEL_ALPHA * (d * d).sum(1))
        p = basis(d)
        m = (p * w[:, None]).T @ p
        coef = np.linalg.solve(m, (p * w[:, None]).T)
        gr += [i] * len(js)
        gc += list(js)
        gx += list(coef[1] / h)
        gy += list(coef[2] / h)
        gl += list((coef[3] + coef[5]) / h / h)
        fr.append(i)
        fc.append(i)
        fv.append(1.0)
        if i < nw:
            continue  # no-slip wall: v = 0
        l = np.array([h * h, 0, 0, c, 0, c])
        g = h * h
        s = np.abs(l).max()
        l, g = l / s, g / s
        y = np.linalg.solve(m + np.outer(l, l), np.eye(6)[:, 0])
        gam[i] = y @ l * g
        fr += [i] * len(js)
        fc += list(js)
        fv += list(-(p @ y) * w)
    filt = sla.splu(sp.csr_matrix((fv, (fr, fc)), shape=(n, n)).tocsc())
    g_x = sp.csr_matrix((gx, (gr, gc)), shape=(n, n))
    g_y = sp.csr_matrix((gy, (gr, gc)), shape=(n, n))
    lap = sp.csr_matrix((gl, (gr, gc)), shape=(n, n))
    fl = np.r_[np.zeros(nw), np.ones(n - nw)]
    s_op = sp.diags(fl)
    wall_rows = (sp.diags(np.r_[normals[:, 0], np.zeros(n - nw)]) @ g_x
                 + sp.diags(np.r_[normals[:, 1], np.zeros(n - nw)]) @ g_y).tolil()
    compat = g_x @ s_op @ g_x + g_y @ s_op @ g_y
    for tau in a.tau:
        op = ((1 - tau) * compat + tau * lap).tolil()
        op[:nw, :] = wall_rows[:nw, :]
        op[0, :] = 0
        op[0, 0] = 1.0  # gauge
        proj = sla.splu(op.tocsc())

        def step(z):
            vx, vy = filt.solve(gam * z[:n]), filt.solve(gam * z[n:])
            rhs = (g_x @ vx + g_y @ vy) / dt
            rhs[:nw] = 0
            rhs[0] = 0
            p = proj.solve(rhs)
            return np.r_[fl * (vx - dt * (g_x @ p)), fl * (vy - dt * (g_y @ p))]

        ev, vec = sla.eigs(sla.LinearOperator((2 * n, 2 * n), matvec=step), k=a.modes,
                           which="LM", maxiter=20000, tol=1e-8)
        for k in np.argsort(-np.abs(ev)):
            mag = np.hypot(np.abs(vec[:n, k]), np.abs(vec[n:, k]))
            j = int(np.argmax(mag))
            print(f"tau {tau:g}: |lambda| = {abs(ev[k]):.5f} ({ev[k].real:+.5f}{ev[k].imag:+.5f}j),"
                  f" mode peak at ({x[j][0]:.3f}, {x[j][1]:.3f})")


if __name__ == "__main__":
    main()
