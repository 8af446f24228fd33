#!/usr/bin/env bash
# Side-by-side BVH read throughput: osteon, three.js's BVHLoader (Node) and bvhio
# and pymotion (Python), on cmu_01_03.bvh and a 50 MB file made from it, in one run on one machine.
# Installs the peers itself into bench/peers/.work (pinned versions).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
work="$here/.work"
data="${OSTEON_DATA:-../shared/data}"
case "$data" in /*) ;; *) data="$root/$data" ;; esac
src="$data/bvh/cmu_01_03.bvh"
[ -f "$src" ] || { echo "bench-peers: $src not found (set OSTEON_DATA)" >&2; exit 1; }
mkdir -p "$work"
THREE_VERSION=0.170.0
BVHIO_VERSION=1.5.4
PYMOTION_VERSION=0.3.4

if [ ! -d "$work/node_modules/three" ]; then
  (cd "$work" && npm install --silent --no-audit --no-fund "three@$THREE_VERSION" >/dev/null)
fi
if [ ! -x "$work/venv/bin/python" ]; then
  python3 -m venv "$work/venv"
  "$work/venv/bin/pip" install -q "bvhio==$BVHIO_VERSION" "upc-pymotion==$PYMOTION_VERSION"
fi
big="$work/cmu_x50MB.bvh"
[ -f "$big" ] || python3 "$here/make_big.py" "$src" "$big" 50000000
cp "$here/threejs_read.mjs" "$work/"

(cd "$root" && cargo build --release --locked --example read_loop -q)
results="$work/results.jsonl"
: > "$results"
for f in "$src" "$big"; do
  out=$("$root/target/release/examples/read_loop" "$f" 10)
  mbs=$(echo "$out" | sed -n 's/^read: .* ms, \([0-9.]*\) MB\/s$/\1/p')
  echo "{\"tool\": \"osteon\", \"file\": \"$f\", \"mb_s\": $mbs}" >> "$results"
done
(cd "$work" && node threejs_read.mjs "$src" "$big") >> "$results"
"$work/venv/bin/python" "$here/bvhio_read.py" "$src" "$big" >> "$results"

python3 - "$results" <<'PY'
import json, sys, os
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
ours = {r["file"]: r["mb_s"] for r in rows if r["tool"] == "osteon"}
print(f"{'tool':28} {'file':22} {'MB/s':>9} {'osteon is':>10}")
for r in rows:
    name = os.path.basename(r["file"])
    ratio = ours[r["file"]] / r["mb_s"]
    print(f"{r['tool']:28} {name:22} {r['mb_s']:9.1f} {ratio:9.1f}x")
    if "read_world_s" in r:
        print(f"{'  + world positions, all frames':28} {name:22} {r['read_world_s']:8.2f}s")
PY
