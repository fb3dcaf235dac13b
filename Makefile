# The same targets run locally, in pre-commit and in CI (.ci/run calls `make install test`).
VENV ?= .venv
PY := $(VENV)/bin/python
PYTHON ?= python3

WASM_TARGET := wasm32-unknown-unknown
WASM := target/$(WASM_TARGET)/wasm/posefield_wasm.wasm

.PHONY: install web lint test test-rust test-ffi test-web test-python bench all fmt

install:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -U pip
	$(PY) -m pip install -q -e ".[test]"
	@# Khronos' glTF validator for tests/test_gltf.py, where npm is (CI requires it: .ci/run).
	@if command -v npm >/dev/null 2>&1; then npm ci --prefix tools/gltf-validator --no-audit --no-fund --silent; \
	else echo "npm not found: the glTF validator tests will skip"; fi
	@# The web: the WebAssembly module, the npm package and the page (`posefield demo --web`).
	@if command -v npm >/dev/null 2>&1; then $(MAKE) --no-print-directory web; \
	else echo "npm not found: the web page is not built (make web) and its tests will skip"; fi

# The core in WebAssembly (crates/posefield-wasm), the npm package's pinned dependencies (web/,
# package-lock.json) and the page, built by esbuild into python/posefield/web.
web:
	@if command -v rustup >/dev/null 2>&1; then rustup target add $(WASM_TARGET) >/dev/null; fi
	cargo build -q --profile wasm --target $(WASM_TARGET) -p posefield-wasm
	mkdir -p web/dist && cp $(WASM) web/dist/posefield.wasm
	npm ci --prefix web --no-audit --no-fund --silent
	node web/build.mjs

fmt:
	cargo fmt --all
	$(PY) -m ruff check --fix python tests benchmarks examples web/test
	$(PY) -m ruff format python tests benchmarks examples web/test

lint:
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc -p posefield-core -p posefield-ffi --no-deps -q
	$(PY) -m ruff check python tests benchmarks examples web/test
	$(PY) -m ruff format --check python tests benchmarks examples web/test
	$(PY) -m mypy.stubtest posefield._core --allowlist python/posefield/stubtest-allowlist.txt

test-rust:
	cargo test -p posefield-core

# The C ABI and its bindings: the crate's own tests, then the C, C# and C++ bindings against the
# Python Solver (tests/test_ffi.py: needs gcc, g++, libgtest-dev, Mono and valgrind).
test-ffi:
	cargo test -p posefield-ffi
	$(PY) -m pytest -q tests/test_ffi.py

# The npm package against the Python Solver (web/test, node --test; the page's browser tests are
# tests/test_web.py).
test-web:
	@dbs=$$(mktemp -d) && trap 'rm -rf "$$dbs"' EXIT && cd web && \
	POSEFIELD_PYTHON=$(abspath $(PY)) POSEFIELD_WEB_DATABASES=$$dbs node --test test/*.test.mjs

test-python:
	$(PY) -m pytest -q --ignore=tests/test_ffi.py

test: lint test-rust test-ffi test-web test-python

bench:
	cargo bench -p posefield-core
	cargo bench -p posefield-ffi --bench abi
	$(PY) benchmarks/library_fk.py

all: install test
