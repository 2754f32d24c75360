# SD Stylize. `make demo` and `make test` do the whole set-up first (see README.md).
PY := .venv/bin/python

.PHONY: setup demo test test-core test-python bench lint format clean

setup:
	@bash scripts/setup/setup.sh

demo: setup
	$(PY) -m sdstylize.demo --out out

test: setup test-core test-python

test-core:
	ctest --test-dir build/plugin --output-on-failure

test-python:
	$(PY) -m pytest -q tests

bench: setup
	$(PY) bench/run.py --out bench/results.json

lint:
	$(PY) -m ruff check scripts tests bench
	$(PY) -m ruff format --check scripts tests bench
	clang-format --dry-run --Werror $$(git ls-files 'plugin/*.cpp' 'plugin/*.h')

format:
	$(PY) -m ruff format scripts tests bench
	$(PY) -m ruff check --fix scripts tests bench
	clang-format -i $$(git ls-files 'plugin/*.cpp' 'plugin/*.h')

clean:
	rm -rf build out
