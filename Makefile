# Curve Morph: every entry point sets up what it needs on a fresh machine.
# The README's two commands are `make demo` and `make test`.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell sha1sum requirements.txt | cut -c1-12)

.PHONY: venv test test-fast lint format demo figures bench bench-peer extension blender \
	test-blender clean clean-blender

$(STAMP): requirements.txt
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt
	@rm -f $(VENV)/.installed-*
	@touch $@

venv: $(STAMP)

# The peer benchmark's own environment: fdasrsf needs numpy 2, Blender's bpy numpy 1.26.
PEER := .venv-peer
PEER_STAMP := $(PEER)/.installed-$(shell sha1sum benchmarks/peer/requirements.txt | cut -c1-12)

$(PEER_STAMP): benchmarks/peer/requirements.txt
	@test -x $(PEER)/bin/python || $(PYTHON) -m venv $(PEER)
	$(PEER)/bin/python -m pip install -q --disable-pip-version-check -r benchmarks/peer/requirements.txt
	@rm -f $(PEER)/.installed-*
	@touch $@

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: $(STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

# The whole suite: lint, solver tests, add-on tests on the real bpy module, and the
# real-Blender tier (set up by `make blender` on first use).
test: lint extension
	$(PY) -m pytest
	$(MAKE) test-blender

test-fast: $(STAMP)
	$(PY) -m pytest -x -q

# The main job on built-in inputs: the paper's figures from real solves, then the demo
# scene baked by the add-on and rendered. Outputs go to out/.
demo: $(STAMP)
	@mkdir -p out
	@start=$$(date +%s); $(PY) -m solver_core figures --out out/figures > out/figures.log 2>&1 \
	|| { tail -n 30 out/figures.log; exit 1; }; \
	echo "demo: paper figures: $$(ls out/figures/*.png | tr '\n' ' ')($$(( $$(date +%s) - start )) s)"
	@start=$$(date +%s); \
	$(PY) demo_blend/build_demo.py --out out/curve_morph_demo.blend --render out/render \
	> out/demo.log 2>&1 || { tail -n 30 out/demo.log; exit 1; }; \
	grep '^demo: ' out/demo.log; \
	echo "demo: built and rendered in $$(( $$(date +%s) - start )) s (Blender's log: out/demo.log)"

figures: $(STAMP)
	$(PY) -m solver_core figures --out docs/figures

bench: $(STAMP)
	$(PY) -m solver_core bench --out docs/benchmarks.json
	$(PY) benchmarks/addon_bench.py
	$(PY) benchmarks/addon_bench.py --render

# fdasrsf's path_straightening side by side with solver_core (docs/benchmarks.md, "Peer").
bench-peer: $(STAMP) $(PEER_STAMP)
	$(PY) benchmarks/peer/compare.py --out docs/peer_benchmark.json

extension: $(STAMP)
	$(PY) tools/build_extension.py

blender:
	bash tools/setup_blender.sh

# The real-Blender tier: Debian's Blender 4.3 in a chroot (made on first use, ~90 s).
test-blender: $(STAMP) extension
	bash tools/setup_blender.sh
	$(PY) -m pytest tests/blender

clean:
	rm -rf $(VENV) $(PEER) wheels dist .pytest_cache .ruff_cache

# Kept apart from `clean`: rebuilding the chroot takes a while.
clean-blender:
	rm -rf .blender
