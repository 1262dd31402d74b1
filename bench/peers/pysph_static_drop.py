#!/usr/bin/env python3
"""PySPH (weakly compressible SPH, CSF surface tension schemes) on the static drop, at three
resolutions and one or more schemes, written in meniscus's report format
(bench/peers/results/pysph.json, one case `static-drop` per scheme, code `pysph-SCHEME`) so that
`meniscus validate --peer` puts it on the same plots.

PySPH is installed from PyPI into bench/peers/.venv by bench/peers/pysph.sh; nothing of PySPH is
in this repository: this script runs PySPH's own example `surface_tension.equilibrium_rod`
(a rod R = 0.25 in the periodic unit box, sigma = 1, rho = 1, nu = 0.05, c0 = 20, quintic
spline, h = 1.5 dx, fixed time step) through PySPH's Application API. The example has no
resolution option (its particle count is the module constant nx = 50, R/dx = 12.5), so this
script sets nx and the module constants the example derives from it (dx, particle volume, h0,
epsilon and the time step, by the example's own formulas) before building the application.

Measured, as the example's post-processing does (results.npz: mean p of the particles away
from the interface, N < 1, inside r < R minus outside): the pressure jump over time; reported
is the error of its mean over the second half of the run against sigma / R = 4, with its
noise (standard deviation over the same outputs, relative to sigma / R), and the spurious-
current capillary number mu max|v| / sigma (mu = rho nu = 0.05) at the last output.
CPU seconds are those of the time loop (`app.run()`) only: PySPH's one-off compilation of the
generated code is done first by a short warm-up run and reported apart (params.compile_cpu_s).
"""
import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time

from peer_report import load_report, machine

SIGMA, RADIUS, RHO, NU = 1.0, 0.25, 1.0, 0.05
EXAMPLE = "pysph.examples.surface_tension.equilibrium_rod"


def set_resolution(m, nx):
    """Set the example module's resolution constants (the example's own formulas)."""
    m.nx = nx
    m.dx = m.Lx / nx
    m.volume = m.dx * m.dx
    m.h0 = m.hdx * m.dx
    m.epsilon = 0.01 / m.h0
    m.dt1 = 0.25 * math.sqrt(m.rho0 * m.h0 ** 3 / (2.0 * math.pi * m.sigma))
    m.dt2 = 0.25 * m.h0 / m.c0
    m.dt3 = 0.125 * m.rho0 * m.h0 * m.h0 / m.nu
    m.dt = 0.9 * min(m.dt1, m.dt2, m.dt3)


def child(a):
    """One PySPH run in this process; prints a JSON line with its measurements."""
    import importlib

    import numpy as np

    m = importlib.import_module(EXAMPLE)
    set_resolution(m, a.nx)
    app = m.MultiPhase(fname="rod")
    argv = ["--scheme", a.scheme, "--tf", str(a.tf), "-d", a.dir, "-q", "--pfreq", str(a.pfreq)]
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    app.run(argv)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    out = {"cpu": cpu, "dt": m.dt, "steps": int(math.ceil(a.tf / m.dt - 1e-9)), "particles": None}
    if not a.measure:
        print(json.dumps(out))
        return
    app.post_process()
    res = np.load(os.path.join(a.dir, "results.npz"))
    t, dp = np.asarray(res["t"], float), np.asarray(res["dp"], float)
    from pysph.solver.utils import load

    vmax = []
    for f in app.output_files:
        d = load(f)
        pa = d["arrays"]["fluid"]
        vmax.append((float(d["solver_data"]["t"]), float(np.sqrt(pa.u ** 2 + pa.v ** 2).max())))
        out["particles"] = int(len(pa.x))
        out["time"] = float(d["solver_data"]["t"])
    out["t"] = t.tolist()
    out["dp"] = dp.tolist()
    out["vmax"] = vmax
    print(json.dumps(out))


def run_child(nx, scheme, tf, pfreq, measure):
    with tempfile.TemporaryDirectory(prefix=f"pysph-{scheme}-{nx}-") as d:
        cmd = [sys.executable, os.path.abspath(__file__), "--child", "--nx", str(nx), "--scheme", scheme,
               "--tf", str(tf), "--pfreq", str(pfreq), "--dir", d] + (["--measure"] if measure else [])
        t0 = time.time()
        p = subprocess.run(cmd, capture_output=True, text=True, cwd=d)
        wall = time.time() - t0
        line = next((l for l in reversed(p.stdout.splitlines()) if l.startswith("{")), None)
        if p.returncode != 0 or line is None:
            return None, wall, (p.stderr or p.stdout)[-400:]
        return json.loads(line), wall, None


def run(nx, scheme, tf):
    exact = SIGMA / RADIUS
    # Warm-up: compiles (or finds in PySPH's cache) the generated code.
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    warm, _, _ = run_child(nx, scheme, 0.002, 1000, False)
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    compile_cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime) - (warm["cpu"] if warm else 0.0)
    dt_est = 0.9 * 0.25 * 1.5 / nx / 20.0
    pfreq = max(1, int(round(tf / dt_est / 80)))  # about 80 outputs
    out, wall, err = run_child(nx, scheme, tf, pfreq, True)
    res = {
        "resolution": RADIUS * nx,
        "params": {"scheme": scheme, "nx": nx, "particles_per_side": nx, "tf": tf, "radius": RADIUS,
                   "sigma": SIGMA, "density": RHO, "kinematic_viscosity": NU, "c0": 20.0, "hdx": 1.5,
                   "output_every_steps": pfreq, "compile_cpu_s": round(max(0.0, compile_cpu), 2)},
        "status": "completed",
        "particles": nx * nx,
        "wall_particles": 0,
        "steps": 0,
        "time": tf,
        "wall_seconds": wall,
        "cpu_seconds": None,
        "metrics": [],
        "errors": {},
        "exact": {"pressure_jump": exact},
        "measured": {},
    }
    if out is None:
        res["status"] = "failed"
        res["reason"] = err
        res["metrics"] = [{"key": k, "error": None, "met": False} for k in ("pressure_jump", "capillary_number")]
        return res
    res["cpu_seconds"] = out["cpu"]
    res["steps"] = out["steps"]
    res["time"] = out.get("time", tf)
    res["particles"] = out["particles"] or nx * nx
    t, dp = out["t"], out["dp"]
    half = [p for s, p in zip(t, dp) if s >= 0.5 * tf - 1e-12 and math.isfinite(p)]
    mean = sum(half) / len(half)
    std = math.sqrt(sum((p - mean) ** 2 for p in half) / len(half))
    mu = RHO * NU
    vend = out["vmax"][-1][1]
    vhalf = [v for s, v in out["vmax"] if s >= 0.5 * tf - 1e-12]
    err = mean / exact - 1.0
    ca = mu * vend / SIGMA
    finite = math.isfinite(err) and math.isfinite(ca)
    if not finite:
        res["status"] = "diverged"
        res["reason"] = "non-finite pressure or velocity"
    res["measured"] = {"pressure_jump": mean, "pressure_jump_noise": std, "pressure_jump_final": dp[-1],
                       "max_speed": vend, "max_speed_mean_second_half": sum(vhalf) / len(vhalf),
                       "capillary_number": ca, "outputs_averaged": float(len(half)),
                       "time_step": out["dt"], "cpu_seconds_per_step": out["cpu"] / max(1, out["steps"])}
    res["errors"] = {"pressure_jump": err, "pressure_jump_noise": std / exact, "capillary_number": ca}
    res["metrics"] = [
        {"key": "pressure_jump", "error": err if finite else None, "met": finite and abs(err) <= 0.01},
        {"key": "capillary_number", "error": ca if finite else None, "met": finite and abs(ca) <= 1e-4},
    ]
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="bench/peers/results/pysph.json")
    ap.add_argument("--schemes", nargs="+", default=["adami", "morris"])
    ap.add_argument("--nx", type=int, nargs="+", default=[25, 35, 50],
                    help="particles per side of the unit box (R/dx = nx / 4; the example's default is 50)")
    ap.add_argument("--tf", type=float, default=2.0, help="end time (40 viscous times R^2/nu at 2)")
    # Internal: one run in a child process.
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--scheme", help=argparse.SUPPRESS)
    ap.add_argument("--pfreq", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--dir", help=argparse.SUPPRESS)
    ap.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        a.nx = a.nx[0]
        child(a)
        return
    report = load_report(a.out)
    import pysph

    for scheme in a.schemes:
        runs = []
        for nx in sorted(a.nx):
            r = run(nx, scheme, a.tf)
            e = r["errors"]
            print(f"pysph {scheme} nx = {nx} (R/dx = {r['resolution']}): {r['status']}, "
                  f"jump error {e.get('pressure_jump')} +- {e.get('pressure_jump_noise')}, "
                  f"Ca {e.get('capillary_number')}, {r['cpu_seconds']} s CPU", file=sys.stderr)
            runs.append(r)
        code = f"pysph-{scheme}"
        c = {
            "id": "static-drop",
            "title": f"Static drop (rod) R = 0.25 in the periodic unit box, sigma = 1, rho = 1, nu = 0.05 "
                     f"(La = 200), t = {a.tf:g}: PySPH example surface_tension.equilibrium_rod, scheme {scheme} "
                     "(WCSPH, c0 = 20, quintic spline, h = 1.5 dx)",
            "code": code,
            "setup": f"pysph {pysph.__version__} equilibrium_rod --scheme {scheme} --tf {a.tf:g}, nx = "
                     f"{'/'.join(map(str, sorted(a.nx)))} particles per side (R/dx = "
                     f"{'/'.join(f'{n / 4:g}' for n in sorted(a.nx))}), one thread; error of the mean jump "
                     "over the second half of the run, noise = its standard deviation (errors.pressure_jump_noise)",
            "resolution_name": "R/dx",
            "metrics": [
                {"key": "pressure_jump", "unit": "relative", "target": 0.01, "source": "#3: 1 % at R/dx = 20"},
                {"key": "capillary_number", "unit": "absolute", "target": 1e-4, "source": "#3: Ca_sp < 1e-4"},
            ],
            "runs": runs,
            "orders": [],
        }
        report["cases"] = [x for x in report["cases"] if not (x["id"] == c["id"] and x["code"] == code)]
        report["cases"].append(c)
        report["generated"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        report["machine"] = machine()
        report["version"] = pysph.__version__
        report["total_wall_seconds"] = sum(r["wall_seconds"] for x in report["cases"] for r in x["runs"])
        os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
        with open(a.out, "w") as f:
            json.dump(report, f, indent=1)
    print(f"wrote {a.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
