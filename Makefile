# Two commands do everything on a fresh machine: `make demo` and `make test`.
# Each creates .venv when missing and installs the project into it with pip.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: demo test test-slow sweep lint bench assets clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --upgrade pip "setuptools>=77" wheel
	# torch first and pinned: pip takes the CPU wheel of 2.13.0 from this machine's disk
	# (its find-links), so the project's range (<2.14) never pulls a multi-GB CUDA build.
	$(BIN)/python -m pip install "torch==2.13.0"
	$(BIN)/python -m pip install -e ".[dev]"
	touch $@

demo: $(STAMP)
	$(BIN)/beetle-sim run --controller pcontroller --kp 0.5 --t-update 1.0 --beetle-id 0 --seed 0 --out demo/run

test: $(STAMP) lint
	$(BIN)/python -m pytest

test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow

sweep: $(STAMP)
	$(BIN)/beetle-sim sweep --out out/sweep

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: $(STAMP)
	$(BIN)/beetle-sim bench

assets: $(STAMP)
	$(BIN)/beetle-sim build-assets

clean:
	rm -rf $(VENV) build dist *.egg-info demo out
