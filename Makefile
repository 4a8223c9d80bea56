# lcpersona: `make demo` sets everything up in .venv and runs the demo; `make test` runs the suite.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test lint bench

$(STAMP): pyproject.toml Makefile
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	# the CPU build of torch first, so sentence-transformers does not pull a CUDA build
	$(BIN)/python -m pip install -q "torch==2.13.0"
	$(BIN)/python -m pip install -q -e ".[dev]"
	@if $(BIN)/python -m pip list 2>/dev/null | grep -iqE '^(nvidia|triton)'; then \
		echo "error: a CUDA package was installed into $(VENV)" >&2; exit 1; fi
	touch $(STAMP)

setup: $(STAMP)

demo: setup
	$(BIN)/lcpersona demo

lint: setup
	$(BIN)/ruff check lcpersona tests benchmarks examples
	$(BIN)/ruff format --check lcpersona tests benchmarks examples
	$(BIN)/mypy

test: lint
	$(BIN)/python -m pytest

bench: setup
	$(BIN)/python benchmarks/planning.py
