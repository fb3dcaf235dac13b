# The same targets run locally, in pre-commit and in CI (.ci/run calls `make install test`).
VENV ?= .venv
PY := $(VENV)/bin/python
PYTHON ?= python3

.PHONY: install lint test test-rust test-ffi test-python bench all fmt

install:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -U pip
	$(PY) -m pip install -q -e ".[test]"
	@# Khronos' glTF validator for tests/test_gltf.py, where npm is (CI requires it: .ci/run).
	@if command -v npm >/dev/null 2>&1; then npm ci --prefix tools/gltf-validator --no-audit --no-fund --silent; \
	else echo "npm not found: the glTF validator tests will skip"; fi

fmt:
	cargo fmt --all
	$(PY) -m ruff check --fix python tests benchmarks examples
	$(PY) -m ruff format python tests benchmarks examples

lint:
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc -p posefield-core -p posefield-ffi --no-deps -q
	$(PY) -m ruff check python tests benchmarks examples
	$(PY) -m ruff format --check python tests benchmarks examples
	$(PY) -m mypy.stubtest posefield._core --allowlist python/posefield/stubtest-allowlist.txt

test-rust:
	cargo test -p posefield-core

# The C ABI and its bindings: the crate's own tests, then the C, C# and C++ bindings against the
# Python Solver (tests/test_ffi.py: needs gcc, g++, libgtest-dev, Mono and valgrind).
test-ffi:
	cargo test -p posefield-ffi
	$(PY) -m pytest -q tests/test_ffi.py

test-python:
	$(PY) -m pytest -q --ignore=tests/test_ffi.py

test: lint test-rust test-ffi test-python

bench:
	cargo bench -p posefield-core
	cargo bench -p posefield-ffi --bench abi
	$(PY) benchmarks/library_fk.py

all: install test
