# SD Stylize. `make demo` and `make test` do the whole set-up first (see README.md).
PY := .venv/bin/python

.PHONY: setup demo test test-core test-python test-sanitize fuzz bench corpus lint format clean

setup:
	@bash scripts/setup/setup.sh

demo: setup
	$(PY) -m sdstylize.demo --out out

test: setup test-core test-python test-gui

test-core:
	ctest --test-dir build/plugin --output-on-failure

test-python:
	$(PY) -m pytest -q tests

# The core, the plugin and the pymeshlab tests under AddressSanitizer + UBSan (build/sanitize).
test-sanitize: setup
	@bash scripts/sanitize/run.sh

# The whole fuzz corpus (tests/fuzz.py; its fast slice is part of test-python).
fuzz: setup
	$(PY) tests/fuzz.py --json build/fuzz/results.json

bench: setup fuzz test-sanitize
	$(PY) bench/run.py
	$(PY) bench/proxy.py
	$(PY) bench/embedding_accuracy.py --out bench/embedding.md
	$(PY) bench/folds.py
	$(PY) bench/corpus.py
	$(PY) bench/rig.py

# The real game characters of build/samples/corpus: README table and docs/images/corpus.png.
corpus: setup
	$(PY) bench/corpus.py

lint:
	$(PY) -m ruff check scripts tests bench
	$(PY) -m ruff format --check scripts tests bench
	clang-format --dry-run --Werror $$(git ls-files 'plugin/*.cpp' 'plugin/*.h')

format:
	$(PY) -m ruff format scripts tests bench
	$(PY) -m ruff check --fix scripts tests bench
	clang-format -i $$(git ls-files 'plugin/*.cpp' 'plugin/*.h')

clean:
	rm -rf build out plugin/meshlab-sdk

# --- The MeshLab 2025.07 GUI (issue #5) ----------------------------------------------------------
# The GUI is built from the cached MeshLab sources against pymeshlab's runtime, once: the build is
# cached in ~/.cache/sdstylize/meshlab-gui (scripts/setup/build_gui.sh). `make gui` starts it with
# the plugin and a sample character (MESH=file for another); `make test-gui` drives it under Xvfb
# (pytest -m gui; screenshots, logs and preview timings in build/test-artifacts/gui/).
.PHONY: gui test-gui

gui: setup
	@bash scripts/gui/run_gui.sh $(MESH)

test-gui: setup
	$(PY) -m pytest -q -m gui tests/gui

# --- The binary wheel (issue #12) ----------------------------------------------------------------
# `make wheel` builds build/dist/sdstylize-*.whl (scripts/wheel/build.py: pip wheel, then
# auditwheel repair); `make sdist` build/dist/sdstylize-*.tar.gz, which carries the MeshLab
# headers (scripts/wheel/meshlab_headers.py). `make test-wheel` (part of `make test`, through
# tests/test_wheel.py) installs the wheel into a fresh venv and uses it there.
.PHONY: wheel sdist test-wheel

wheel: setup
	$(PY) scripts/wheel/build.py --out build/dist

sdist: setup
	$(PY) scripts/wheel/meshlab_headers.py
	$(PY) -m build --sdist --outdir build/dist

test-wheel: setup
	$(PY) -m pytest -q tests/test_wheel.py
