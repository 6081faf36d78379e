# protodisk: `make demo` builds and runs the main job, `make test` builds and runs every test.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test install lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml Cargo.toml $(shell find crates python -name '*.rs' -o -name '*.py' -o -name Cargo.toml)
	$(BIN)/pip install --quiet ".[test]"
	touch $(STAMP)

install: $(STAMP)

demo: install
	$(BIN)/protodisk run

lint: install
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets --release -- -D warnings
	$(BIN)/ruff check python tests benchmarks examples validation
	$(BIN)/ruff format --check python tests benchmarks examples validation

test: lint
	cargo test --workspace --release --exclude protodisk-python
	cd tests && ../$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) target
