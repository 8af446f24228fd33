#!/usr/bin/env bash
# The runtime side by side with ozz-animation (make bench-ozz): builds ozz's harness
# from ../shared/peers/ozz into target/ozz, then runs it and osteon's runtime_rows on
# the same inputs, interleaved, ROUNDS rounds (default 9); prints osteon / ozz (over 1:
# osteon faster), the median over the rounds of each round's ratio of medians, and the
# range over the rounds; then skinning at 1M vertices against the copy bandwidth
# (STREAM copy, one thread) over osteon's 72 bytes a vertex. The last line reads
# `lowest osteon/ozz median ratio: R (task)`.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
rounds=${ROUNDS:-9}
data="${OSTEON_DATA:-../shared/data}"
case "$data" in /*) ;; *) data="$root/$data" ;; esac
cmu="$data/bvh/cmu_01_03.bvh"
[ -f "$cmu" ] || { echo "ozz.sh: $cmu is missing (OSTEON_DATA)" >&2; exit 1; }
peer="$root/../shared/peers/ozz"
[ -f "$peer/build.sh" ] || { echo "ozz.sh: $peer/build.sh is missing" >&2; exit 1; }
harness=$(bash "$peer/build.sh" "$root/target/ozz")
stream="$(dirname "$harness")/stream"
(cd "$root" && cargo build --release --locked -q -p osteon --features parallel --example runtime_rows)
ours="$root/target/release/examples/runtime_rows"
# Every round's raw lines stay in target/bench-ozz for a second look.
out="$root/target/bench-ozz"
rm -rf "$out"
mkdir -p "$out"
# Each group (forward kinematics, skinning) timed by both sides back to back, the side
# that goes first swapped every round, so that a slow spell of this shared machine
# falls on both sides alike.
for r in $(seq 1 "$rounds"); do
  echo "round $r of $rounds" >&2
  : > "$out/ozz.$r"
  : > "$out/osteon.$r"
  for group in ltm skin; do
    if [ $((r % 2)) -eq 1 ]; then
      "$harness" "$cmu" --only "$group" >> "$out/ozz.$r"
      "$ours" "$cmu" --only "$group" >> "$out/osteon.$r"
    else
      "$ours" "$cmu" --only "$group" >> "$out/osteon.$r"
      "$harness" "$cmu" --only "$group" >> "$out/ozz.$r"
    fi
  done
done
OMP_NUM_THREADS=1 OMP_PROC_BIND=true "$stream" > "$out/stream" || true
cpu=$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')
python3 - "$out" "$rounds" "$cpu" <<'PY'
import statistics, sys
out, rounds, cpu = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def rows(path, column=4):
    # column 4: the median rate over a run's repetitions; 3: the best.
    r = {}
    for line in open(path):
        p = line.split()
        if p and p[0] == "RESULT":
            r[p[1]] = float(p[column])
    return r
tasks = [
    ("ltm_pose_synth31", "local to model, one pose repeated, synthetic tree of 31 joints"),
    ("ltm_pose_synth100", "the same, 100 joints"),
    ("ltm_pose_clip", "the same, the CMU skeleton (38 joints with end sites)"),
    ("ltm_clip", "every frame of cmu_01_03.bvh, locals given"),
    ("skin_100000_t1", "LBS, 4 influences, positions + normals, 100 k vertices, one thread"),
    ("skin_1000000_t1", "the same, 1 M vertices"),
    ("skin_100000_t2", "LBS 100 k vertices, two threads"),
]
print(f"machine: {cpu}")
print(f"| task | osteon (median) | ozz (median) | osteon / ozz | rounds | best rates |")
print("|---|---|---|---|---|---|")
lowest = None
ours_1m = []
for key, label in tasks:
    ratios, os_, oz = [], [], []
    for r in range(1, rounds + 1):
        a, b = rows(f"{out}/osteon.{r}"), rows(f"{out}/ozz.{r}")
        if key in a and key in b:
            ratios.append(a[key] / b[key]); os_.append(a[key]); oz.append(b[key])
    if not ratios:
        print(f"| {label} | - | - | - | - | - |"); continue
    m = statistics.median(ratios)
    # The same from each side's best repetition over all rounds: what either can do
    # when the machine leaves it alone.
    best = lambda side: max(rows(f"{out}/{side}.{r}", 3).get(key, 0) for r in range(1, rounds + 1))
    unit = "M joints/s" if key.startswith("ltm") else "M vertices/s"
    print(f"| {label} | {statistics.median(os_):.1f} {unit} | {statistics.median(oz):.1f} | {m:.2f} | {min(ratios):.2f}-{max(ratios):.2f} | {best('osteon') / best('ozz'):.2f} |")
    if key == "skin_1000000_t1":
        ours_1m = os_
    if lowest is None or m < lowest[0]:
        lowest = (m, label)
try:
    copy = float(open(f"{out}/stream").read().split("copy_GBps")[1].split()[0])
    bound = copy * 1e9 / 72 / 1e6
    best = max(ours_1m) if ours_1m else float("nan")
    print(f"skinning 1 M vertices, one thread: {statistics.median(ours_1m):.1f} M vertices/s median, {best:.1f} best; copy bound {bound:.1f} M vertices/s (STREAM copy {copy:.2f} GB/s over 72 bytes a vertex): {100 * statistics.median(ours_1m) / bound:.0f} % median, {100 * best / bound:.0f} % best")
except Exception as e:
    print(f"no STREAM figure ({e})")
print(f"lowest osteon/ozz median ratio: {lowest[0]:.2f} ({lowest[1]})")
PY
