# Two entry points, both from a fresh clone: `make demo` and `make test` (README, Quick start).
# Each creates .venv and installs the pinned project into it first.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= out
export MUJOCO_GL ?= egl

.PHONY: setup demo test bench bench-sweep clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
	touch $@

# The main job: the paper's 1.5 m transfer under the best controller, logged, rendered, measured.
demo: setup
	$(BIN)/cranetwin run --task transfer --controller lqr --seed 0 \
		-o $(OUT)/transfer.mcap --video $(OUT)/transfer.mp4 \
		--metrics $(OUT)/transfer_metrics.json --overwrite

test: setup
	$(BIN)/python -m pytest -q

bench: setup
	$(BIN)/python scripts/bench.py

bench-sweep: setup
	mkdir -p $(OUT) && $(BIN)/python scripts/bench_sweep.py -o $(OUT)/bench_sweep.json

clean:
	rm -rf $(OUT) .pytest_cache
