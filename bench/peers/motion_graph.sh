#!/usr/bin/env bash
# Motion graph build beside fairmotion in one run: the four games105 clips, osteon graph
# against fairmotion's MotionGraph (its main.py defaults, 2 workers). Installs
# fairmotion into bench/peers/.work/fm (pinned; without its PyTorch pin, which the
# motion graph does not use).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
data="${OSTEON_DATA:-../shared/data}"
case "$data" in /*) ;; *) data="$root/$data" ;; esac
work="$here/.work"
mkdir -p "$work"
if [ ! -x "$work/fm/bin/python" ] || ! "$work/fm/bin/python" -c "import fairmotion" 2>/dev/null; then
  python3 -m venv "$work/fm"
  "$work/fm/bin/pip" install -q --no-deps fairmotion==0.0.4
  "$work/fm/bin/pip" install -q numpy==2.4.6 scipy==1.17.1 networkx==3.6.1 tqdm==4.70.1 matplotlib==3.11.2
fi
(cd "$root" && cargo build --release --locked -q -p osteon-cli)
files=()
for n in walk_forward walk_and_turn_left run_forward idle; do files+=("$data/bvh/games105_$n.bvh"); done
"$work/fm/bin/python" "$here/fairmotion_graph.py" "$root/target/release/osteon" "${files[@]}" 2> /dev/null
