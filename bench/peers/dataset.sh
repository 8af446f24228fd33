#!/usr/bin/env bash
# `osteon dataset` end to end (read, features, write) in MB/s of BVH: on one core and
# on all, into memory (tmpfs: the compute) and onto the disk; a Dask LocalCluster of
# one and two workers; and the peer, a loop over pymotion computing the same features
# and writing them with numpy, on one core. All in one run on one machine. The corpus
# (about 100 MB: the real captures, each copied with one value changed so that no two
# files are the same) is made here, in bench/peers/.work.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
work="$here/.work"
data="${OSTEON_DATA:-../shared/data}"
case "$data" in /*) ;; *) data="$root/$data" ;; esac
[ -d "$data/bvh" ] || { echo "dataset bench: $data/bvh not found (set OSTEON_DATA)" >&2; exit 1; }
PYMOTION_VERSION=0.3.4
mkdir -p "$work"
if [ ! -x "$work/venv/bin/python" ]; then
  python3 -m venv "$work/venv"
  "$work/venv/bin/pip" install -q "bvhio==1.5.4" "upc-pymotion==$PYMOTION_VERSION"
fi
corpus="$work/dataset_corpus"
if [ ! -d "$corpus" ]; then
  python3 - "$data/bvh" "$corpus" <<'PY'
import os, sys
src, out = sys.argv[1], sys.argv[2]
os.makedirs(out)
names = sorted(f for f in os.listdir(src) if f.endswith(".bvh"))
k = 0
size = 0
while size < 100e6:
    for n in names:
        head, motion = open(os.path.join(src, n)).read().split("MOTION", 1)
        lines = motion.split("\n")
        vals = lines[3].split()
        vals[0] = repr(float(vals[0]) + 0.001 * (k + 1))  # another first value: another hash
        lines[3] = " ".join(vals)
        p = os.path.join(out, f"{k:04d}_{n}")
        open(p, "w").write(head + "MOTION" + "\n".join(lines))
        size += os.path.getsize(p)
        k += 1
PY
fi
(cd "$root" && cargo build --release --locked -q -p osteon-cli)
bin="$root/target/release/osteon"
mem=/dev/shm
[ -d "$mem" ] && [ -w "$mem" ] || mem="$work"
run() { # label, threads, folder, extra flags
  rm -rf "$3/bench.zarr"
  local line
  line=$(RAYON_NUM_THREADS=$2 "$bin" dataset "$corpus" -o "$3/bench.zarr" --quiet "${@:4}")
  rm -rf "$3/bench.zarr"
  echo "$1: $(echo "$line" | grep -o '[0-9.]* MB in [0-9.]* s ([0-9]* MB/s)')"
}
echo "corpus: $(ls "$corpus" | wc -l) files, $(du -sm "$corpus" | cut -f1) MB; cores: $(nproc)"
for round in 1 2 3; do
  run "round $round, one core, into memory, default features" 1 "$mem"
  run "round $round, one core, into memory, rot6d,positions,contacts,root" 1 "$mem" --features rot6d,positions,contacts,root
  run "round $round, all cores, into memory, default features" "$(nproc)" "$mem"
done
run "all cores, onto the disk, default features" "$(nproc)" "$work"
"$root/.venv/bin/python" "$here/dataset_dask.py" "$mem/dask" "$corpus"
rm -rf "$mem/dask"
# The peer on a tenth of the corpus (it is slow), one core.
files=$(ls "$corpus"/*.bvh | head -n $(( $(ls "$corpus" | wc -l) / 10 )))
echo "pymotion $PYMOTION_VERSION loop + numpy, one core: $("$work/venv/bin/python" "$here/dataset_pymotion.py" "$mem/pymotion_out" $files)"
rm -rf "$mem/pymotion_out"
