#!/usr/bin/env bash
# IK side by side in one run on this machine: osteon's solvers (ik_timing) and
# three.js's CCDIKSolver (the pinned three.js of viewer/node_modules) on the same
# chain and targets; prints each and osteon's ratio to three.js.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
n=${1:-20000}
(cd "$root" && cargo build --release --locked -q -p osteon --example ik_timing)
data="${OSTEON_DATA:-../shared/data}"
case "$data" in /*) ;; *) data="$root/$data" ;; esac
cmu="$data/bvh/cmu_01_03.bvh"
[ -f "$cmu" ] || cmu=""
ours=$("$root/target/release/examples/ik_timing" "$n" $cmu)
three=$(node "$root/viewer/bench/ik_three.mjs" "$n")
echo "$ours"
echo "$three"
python3 - "$ours" "$three" <<'PY'
import sys
rows = {}
for line in (sys.argv[1] + "\n" + sys.argv[2]).splitlines():
    if line.startswith("RESULT "):
        _, name, rate, ok = line.split()
        rows[name] = (float(rate), float(ok))
for s in ("near", "far"):
    t = rows[f"threejs_ccd_{s}"]
    for m in ("Fabrik", "Fabrik_batch", "Ccd", "Dls"):
        o = rows[f"{m}_{s}"]
        print(f"{m:12} {s:5} {o[0]:>10.0f} solves/s ({o[1]:.1f} % reached)  three.js CCD {t[0]:>8.0f}/s ({t[1]:.1f} %)  ratio {o[0] / t[0]:.1f}x")
PY
