# dexmorph: `make demo` and `make test` are all a newcomer needs.
SHELL := /bin/bash
VENV := $(CURDIR)/.venv
PY := $(VENV)/bin/python
CARGO ?= cargo
PYCRATE := crates/dexmorph-py

.PHONY: all build demo test test-rust test-python lint setup develop bench bench-accuracy fuzz clean

all: build

# Toolchain components and the Python virtual environment (maturin, pytest and the oracles).
setup: $(VENV)/.installed
	@rustup component add rustfmt clippy >/dev/null 2>&1 || true

$(VENV)/.installed: $(PYCRATE)/requirements-dev.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r $(PYCRATE)/requirements-dev.txt
	touch $@

build:
	$(CARGO) build --release -p dexmorph-cli

# Builds the Python extension in release mode into the virtual environment.
develop: setup
	cd $(PYCRATE) && VIRTUAL_ENV=$(VENV) PATH=$(VENV)/bin:$$PATH $(VENV)/bin/maturin develop --release --quiet

demo: setup build
	./target/release/dexmorph demo -o demo-out

test: setup lint test-rust test-python

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --quiet -- -D warnings
	$(VENV)/bin/ruff check $(PYCRATE)/python $(PYCRATE)/tests bench

test-rust:
	$(CARGO) test --workspace --quiet

test-python: develop
	cd $(PYCRATE) && $(PY) -m mypy.stubtest dexmorph._dexmorph --allowlist stubtest-allowlist.txt
	$(PY) -m pytest -q $(PYCRATE)/tests

# Speed against the peers, side by side (figures in bench-out/).
bench: setup build develop
	$(PY) -m pip install --quiet -r bench/requirements.txt
	$(CARGO) bench -p dexmorph
	$(CARGO) bench -p dexmorph-io --bench dex_format
	$(PY) bench/dexelize_vs_embree.py
	$(PY) bench/offset_vs_peers.py
	$(PY) bench/slice_throughput.py
	$(PY) bench/export_bench.py
	$(PY) bench/mesh_path_vs_peers.py

# The slow accuracy sweeps (all models, all families) against the exact oracles.
bench-accuracy: setup develop
	$(PY) -m pytest -q -m slow $(PYCRATE)/tests

fuzz:
	bash fuzz/run.sh $(FUZZ_SECONDS)

clean:
	$(CARGO) clean
	rm -rf demo-out bench-out $(VENV)
