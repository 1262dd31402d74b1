#!/usr/bin/env bash
# The whole-run measurements of docs/PERFORMANCE.md: a static drop (density ratio 1000) at
# R/dx = 25 (9 801 particles) and 80 (101 761), on 1 and 2 rayon threads, 20 steps each.
# Prints wall and CPU seconds, particle-steps/s, the stage split, solver iterations and peak RSS.
# Usage: scripts/perf.sh [resolutions...]   (default: 25 80; needs python3 and GNU time)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/meniscus
out=$(mktemp -d)
res=("$@")
[ ${#res[@]} -eq 0 ] && res=(25 80)
for r in "${res[@]}"; do
  # About 20 steps: the step count grows as (R/dx)^3 at a fixed end time (measured), so the
  # end time is scaled down with it.
  vt=$(python3 -c "print(round(1.0 * (25 / $r) ** 3, 6))")
  $bin preset static-drop --set resolution="$r" --set density_out=0.001 \
    --set viscous_times="$vt" >"$out/d$r.json"
  for t in 1 2; do
    RAYON_NUM_THREADS=$t /usr/bin/time -f "%M" -o "$out/rss" \
      $bin run --quiet --out "$out/r${r}t$t" "$out/d$r.json" >/dev/null || true
    python3 - "$out/r${r}t$t/summary.json" "$(cat "$out/rss")" "$t" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
rss_kib, threads = float(sys.argv[2]), sys.argv[3]
n, steps = s["particles"] + s["wall_particles"], s["steps"]
print(f"N={n} threads={threads} status={s['status']} steps={steps} wall={s['wall_seconds']:.2f}s "
      f"cpu={s.get('cpu_seconds', 0):.2f}s particle-steps/s={n * steps / s['wall_seconds']:.3g} "
      f"peak RSS={rss_kib / 1024:.0f} MiB ({rss_kib * 1024 / n:.0f} B/particle)")
print("  stages:", ", ".join(f"{k} {v:.2f}" for k, v in sorted(s["stage_seconds"].items(), key=lambda kv: -kv[1])))
print("  solver:", s["solver"])
print("  pressure jump error:", s.get("errors", {}).get("pressure_jump"))
PY
  done
done
rm -rf "$out"
