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

# A short replication on the physics (6 beetles x 3 trials: Table S2 beside the paper's, the
# trajectory figures) and one P-controlled trial's video, in about a minute.
# The demo's sweep runs in one process, without Ray: for 18 trials Ray's start-up costs more than
# a second core gains (15.8 s against 17.0 s measured). It starts afresh each time: a sweep
# folder from an older configuration would be refused, not resumed (the demo is under a minute).
demo: $(STAMP)
	rm -rf demo/sweep
	$(BIN)/beetle-sim sweep --beetles 6 --trials 3 --workers 1 --out demo/sweep
	$(BIN)/beetle-sim render --controller pcontroller --fps 10 --out demo/trial.mp4
	@echo "demo: demo/sweep/report.md (Table S2, findings, figures) and demo/trial.mp4."
	@echo "next: make sweep (the paper's 19 beetles x 12 trials, ~2-4 min), beetle-sim --help, README.md"

# The suite on TEST_WORKERS processes (pytest-xdist; default 2, this CI machine's cores): its
# tests are mostly one core each, waiting on subprocesses or Ray in between. Tests that share an
# expensive module fixture stay on one worker (--dist loadgroup, tests/conftest.py).
# TEST_WORKERS=0 runs it in this one process.
TEST_WORKERS ?= 2
test: $(STAMP) lint
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadgroup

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
