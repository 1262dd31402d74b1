"""Helpers shared by the peer drivers (bench/peers/*.py): the machine record, the existing
report file to extend, and a timed gerris2D run. Our code only; no peer code."""

import json
import os
import platform
import resource
import subprocess
import time


def machine():
    """The machine record of meniscus's report format: CPU model, cores, OS."""
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "cores": os.cpu_count() or 1, "os": platform.platform()}


def load_report(path):
    """The report already at `path` (its other cases are kept), or an empty one."""
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return {"format": 1, "quick": False, "threads": 1, "total_wall_seconds": 0.0, "cases": []}


def run_gerris(d, case_text):
    """Write `case_text` to d/case.gfs and run gerris2D there (as root under MPI's consent);
    returns (completed process, wall seconds, CPU seconds = user + system of the child)."""
    with open(os.path.join(d, "case.gfs"), "w") as f:
        f.write(case_text)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.time()
    p = subprocess.run(["gerris2D", "case.gfs"], cwd=d, env=env, capture_output=True, text=True)
    wall = time.time() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return p, wall, cpu
