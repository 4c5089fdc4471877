# Curve Morph: every entry point sets up what it needs on a fresh machine.
# The README's two commands are `make demo` and `make test`.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell sha1sum requirements.txt | cut -c1-12)

# Python 3.13, the Python of official Blender from 5.1 on: python3.13 on PATH, else one that
# pyenv installed.
ifndef PYTHON313
PYTHON313 := $(shell for p in python3.13 $$(pyenv root 2>/dev/null)/versions/3.13*/bin/python3.13; \
	do "$$p" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 13))' 2>/dev/null \
	&& { command -v "$$p"; break; }; done)
endif
# The solver's tests on Python 3.13 with numpy 2 and the JAX the extension bundles.
VENV313 := .venv-py313
STAMP313 := $(VENV313)/.installed-$(shell sha1sum requirements-py313.txt | cut -c1-12)
# bpy 5.2.3 and 5.1.0 without JAX, for the official zip installed as Blender installs it.
BPY52 := .venv-bpy5.2
BPY52_STAMP := $(BPY52)/.installed-$(shell sha1sum requirements-bpy5.2.txt | cut -c1-12)
BPY51 := .venv-bpy5.1
BPY51_STAMP := $(BPY51)/.installed-$(shell sha1sum requirements-bpy5.1.txt | cut -c1-12)
LINUX_ZIP = dist/curve_morph-$(shell sed -n 's/^version = "\(.*\)"/\1/p' blender_manifest.toml)-linux_x64.zip

.PHONY: venv test test-fast lint format demo figures bench bench-peer bench-quality bench-parts \
	extension blender test-blender test-py313 test-bpy test-bpy5.2 test-bpy5.1 clean clean-blender

$(STAMP): requirements.txt
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt
	@rm -f $(VENV)/.installed-*
	@touch $@

venv: $(STAMP)

# A venv on Python 3.13 from a requirements file: $(call venv313,DIR,REQUIREMENTS).
define venv313
	@test -n "$(PYTHON313)" || { echo "no Python 3.13: put python3.13 on PATH or set PYTHON313" >&2; exit 1; }
	@test -x $(1)/bin/python || $(PYTHON313) -m venv $(1)
	$(1)/bin/python -m pip install -q --disable-pip-version-check -r $(2)
	@rm -f $(1)/.installed-*
	@touch $@
endef

$(STAMP313): requirements-py313.txt
	$(call venv313,$(VENV313),requirements-py313.txt)

$(BPY52_STAMP): requirements-bpy5.2.txt
	$(call venv313,$(BPY52),requirements-bpy5.2.txt)

# numpy 1.26.4 (bpy 5.1.0's) has no build for Python 3.13 on the index: pip builds it from its
# source (about 12 CPU-minutes here, so about 6 minutes on 2 cores) and keeps the wheel in its
# cache, so later set-ups on this machine take seconds.
$(BPY51_STAMP): requirements-bpy5.1.txt
	$(call venv313,$(BPY51),requirements-bpy5.1.txt)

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

# The whole suite: lint, solver and add-on tests on the real bpy module (Python 3.11), the
# solver again on Python 3.13, the official zip in bpy 5.2 and 5.1, and the real-Blender tier
# (set up by `make blender` on first use).
test: lint extension
	$(PY) -m pytest
	$(MAKE) test-py313 test-bpy test-blender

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
	$(PY) tests/addon/bench_addon.py
	$(PY) tests/addon/bench_addon.py --render

# fdasrsf's path_straightening side by side with solver_core (docs/benchmarks.md, "Peer").
bench-peer: $(STAMP) $(PEER_STAMP)
	$(PY) benchmarks/peer/compare.py --out docs/peer_benchmark.json

# The morph-quality suite (letters, a horse silhouette, the star and the arm): crossings,
# swelling and bunching of the solved morphs beside the linear blend, and a contact sheet.
# The defaults beside one slide at the last ε (BV²'s slide continuation off) and the paper's
# problem (solver_core.PAPER_PROBLEM), both metrics.
bench-quality: $(STAMP)
	$(PY) benchmarks/quality_bench.py --metrics bv2 h2 --config default='{}' \
		--config unbalanced='{"balance_slide":false}' \
		--config one_slide='{"slide_continuation":false}' \
		--config paper='{"weights":[1,0,1],"self_avoid":false,"align_translation":false,"slide_continuation":false,"balance_slide":false}' \
		--markdown --out docs/quality.json --sheet docs/images/quality_suite.png

# Several parts: words morphed into words (islands and holes) against their letters morphed
# one by one: time, compile time, peak memory, crossings per step, and a contact sheet.
bench-parts: $(STAMP)
	$(PY) benchmarks/parts_bench.py --markdown --out docs/parts.json \
		--sheet docs/images/parts_words.png

# Deprecations of the newer stacks fail these runs: they are fixed, not silenced.
STRICT := -W error::DeprecationWarning -W error::FutureWarning

# The solver's tests on Python 3.13, numpy 2 and the bundled JAX (the stack of Blender 5.2).
test-py313: $(STAMP313)
	$(VENV313)/bin/python -m pytest $(STRICT) tests/solver

# The official Linux zip installed by Blender's own extension install, enabled, and the
# add-on's tests that matter run on it (tests/addon/addon_env.py). Each test enables the add-on
# afresh, and Blender unpacks the zip's wheels on every enable (~3 s), so these are a chosen
# part of the add-on suite: on bpy 5.2.3 (Python 3.13, numpy 2) the zip's own checks, the
# bake, the batch command, renders and refusals; on bpy 5.1.0 (numpy 1.26) those checks,
# enabling and one morph.
ADDON := tests/addon
BPY52_TESTS := $(ADDON)/test_installed.py $(ADDON)/test_bake.py \
	$(ADDON)/test_batch.py::test_one_pair $(ADDON)/test_batch.py::test_jobs_file_with_a_failing_pair \
	$(ADDON)/test_batch.py::test_every_pair_failing_writes_nothing \
	$(ADDON)/test_render.py::test_ends_match_the_curves_and_the_sheet_holds_the_frames \
	$(ADDON)/test_render.py::test_batch_render \
	$(ADDON)/test_render.py::test_exr_frames_are_float_and_the_sheet_is_png \
	$(ADDON)/test_render.py::test_a_failure_midway_leaves_no_files \
	$(ADDON)/test_bad_input.py::test_bad_input_changes_nothing \
	$(ADDON)/test_bad_input.py::test_a_solver_failure_changes_nothing \
	$(ADDON)/test_bad_input.py::test_cancel_mid_solve_changes_nothing \
	$(ADDON)/test_bad_input.py::test_a_failing_bake_removes_what_it_made_and_keeps_the_old_morph
BPY51_TESTS := $(ADDON)/test_installed.py $(ADDON)/test_register.py::test_enable_disable_twice \
	$(ADDON)/test_bake.py::test_bake_keys_ends_and_look

test-bpy: test-bpy5.2 test-bpy5.1

test-bpy5.2: $(BPY52_STAMP) extension
	CURVE_MORPH_ZIP=$(LINUX_ZIP) $(BPY52)/bin/python -m pytest $(STRICT) $(BPY52_TESTS)

test-bpy5.1: $(BPY51_STAMP) extension
	CURVE_MORPH_ZIP=$(LINUX_ZIP) $(BPY51)/bin/python -m pytest $(STRICT) $(BPY51_TESTS)

extension: $(STAMP)
	$(PY) tools/build_extension.py

blender:
	bash tools/setup_blender.sh

# The real-Blender tier: Debian's Blender 4.3 in a chroot (made on first use, ~90 s).
test-blender: $(STAMP) extension
	bash tools/setup_blender.sh
	$(PY) -m pytest tests/blender

clean:
	rm -rf $(VENV) $(PEER) $(VENV313) $(BPY52) $(BPY51) wheels dist .pytest_cache .ruff_cache

# Kept apart from `clean`: rebuilding the chroot takes a while.
clean-blender:
	rm -rf .blender
