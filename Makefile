# The README's commands. `make demo` and `make test` work on a fresh machine with the
# Rust toolchain: cargo fetches the pinned dependencies (Cargo.lock).

CARGO ?= cargo
OSTEON_DATA ?= ../shared/data
export OSTEON_DATA
BIN := target/release/osteon
OUT := out

.PHONY: all build install demo test test-rust test-python test-viewer python bench bench-peers bench-ozz bench-viewer fuzz fmt lint clean

VENV := .venv
PY := $(VENV)/bin/python

all: build

build: viewer/node_modules
	$(CARGO) build --release --locked

# The `osteon` binary into cargo's bin folder (~/.cargo/bin), on the PATH of most Rust
# set-ups; the viewer's files are inside it.
install: viewer/node_modules
	$(CARGO) install --locked --path crates/osteon-cli

# The viewer's three.js (embedded in the binary) and playwright-core (its browser tests).
viewer/node_modules: viewer/package-lock.json
	cd viewer && npm ci --no-audit --no-fund
	touch $@

# The main job on built-in data: make the lecture's robot arm and a walking humanoid,
# describe them, print the joint positions halfway through the walk, write the walk as
# glTF, wrap the walker in a generated body skinned to it, render LBS against DQS on
# the twisted cylinder, then `osteon demo`: the rigged walker (out/demo.glb, and
# out/demo.png with Chromium) shown in the viewer until Ctrl-C.
demo: build
	@mkdir -p $(OUT)
	$(BIN) example robot $(OUT)/robot.bvh
	$(BIN) example walker $(OUT)/walker.bvh
	$(BIN) info $(OUT)/walker.bvh
	$(BIN) fk $(OUT)/walker.bvh --time 0.55 --format csv
	$(BIN) convert $(OUT)/walker.bvh $(OUT)/walker_30fps.bvh --fps 30
	$(BIN) convert $(OUT)/walker.bvh $(OUT)/walker.glb
	$(BIN) body $(OUT)/walker.bvh -o $(OUT)/walker_body.obj
	$(BIN) rig $(OUT)/walker_body.obj $(OUT)/walker.bvh --method heat -o $(OUT)/walker_skinned.glb
	$(BIN) example twist $(OUT)/twist.glb --png $(OUT)/twist.png
	@echo "demo files are in $(OUT)/"
	@# From a terminal the viewer serves until Ctrl-C; from a script (no terminal on
	@# stdin) it writes demo.glb and demo.png and exits, so that scripts never hang.
	if [ -t 0 ]; then $(BIN) demo --dir $(OUT); else $(BIN) demo --dir $(OUT) --no-serve; fi

# Every test: unit, integration, property and real-data tests, the command line's
# tests, formatting, the Python module built and tested in a virtual environment, and
# the viewer in a real browser.
test: test-rust test-python test-viewer

test-rust: tools/node/node_modules viewer/node_modules
	$(CARGO) test --release --locked --features osteon/parallel
	$(CARGO) fmt --all -- --check

# The Khronos glTF validator and three.js, which the glTF tests run under Node.
tools/node/node_modules: tools/node/package-lock.json
	cd tools/node && npm ci --no-audit --no-fund
	touch $@

# The Python module: a virtual environment with pinned tools, `pip install .`, pytest.
python: $(VENV)/.installed viewer/node_modules
	PATH="$(CURDIR)/$(VENV)/bin:$$PATH" $(PY) -m pip install -q --no-build-isolation .

$(VENV)/.installed: python/requirements-test.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install -q -r python/requirements-test.txt
	touch $@

test-python: python
	cd python/tests && ../../$(PY) -m pytest -q

# The viewer in headless Chromium (Debian's chromium; .ci/run installs it).
test-viewer: build
	cd viewer && OSTEON_BIN=$(CURDIR)/$(BIN) node --test --test-concurrency=1 test/

# Criterion benchmarks (BVH read and write, FK, sampling, skinning), skinning against the
# memory bandwidth, bone heat by phase, the skeleton of a bare mesh, the peers side by
# side, the viewer.
bench:
	$(CARGO) bench --locked -p osteon --features parallel
	$(CARGO) run --release --locked -p osteon --example skin_bandwidth --features parallel
	$(CARGO) run --release --locked -p osteon --example cor_timing --features parallel
	$(CARGO) run --release --locked -p osteon --example heat_timing --features parallel
	$(CARGO) run --release --locked -p osteon --example fit_rig_timing --features parallel
	$(CARGO) run --release --locked -p osteon --example volumes_timing -- $(wildcard $(OSTEON_DATA)/bvh/cmu_01_03.bvh $(OSTEON_DATA)/mesh/*.glb)
	$(CARGO) run --release --locked -p osteon --example skeleton_timing -- $(wildcard $(OSTEON_DATA)/bvh/cmu_01_03.bvh $(OSTEON_DATA)/bvh/games105_walk_forward.bvh)
	$(MAKE) bench-peers
	$(MAKE) bench-viewer

# The viewer in headless Chromium (software WebGL): first frame, frames per second.
bench-viewer: build
	node viewer/bench/viewer_bench.mjs

bench-peers: build python
	bash bench/peers/run.sh
	bash bench/peers/ik.sh
	$(PY) bench/peers/python_read.py
	$(PY) bench/peers/skin_numpy.py
	bash bench/peers/motion_graph.sh
	$(PY) bench/peers/distance_numpy.py
	$(PY) bench/peers/matching_numpy.py
	bash bench/peers/dataset.sh
	$(CARGO) run --release --locked -q -p osteon --features parallel --example matching_timing

# The runtime (forward kinematics, skinning) beside ozz-animation, built from
# ../shared/peers/ozz (needs cmake, ninja, g++): interleaved rounds, one table.
bench-ozz:
	bash bench/peers/ozz.sh

# Coverage-guided fuzzing of the BVH reader (needs cargo-fuzz; see fuzz/README.md).
fuzz:
	cd fuzz && RUSTC_BOOTSTRAP=1 cargo fuzz run bvh_read -- -max_total_time=$${FUZZ_SECONDS:-60}

fmt:
	$(CARGO) fmt --all

lint:
	$(CARGO) clippy --all-targets --release -- -D warnings

clean:
	$(CARGO) clean
	rm -rf $(OUT) $(VENV)
