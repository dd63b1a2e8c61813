# Set-up, main job, tests and benchmark from a plain virtual environment.
PY ?= python3.11
VENV ?= .venv
OUT ?= out
BIN := $(VENV)/bin
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: install run test test-fast test-loaded warm-up lint typecheck verify verify-tiny bench bench-tiny figure-nonlinear clean

$(VENV)/.requirements: requirements.txt constraints.txt
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -r requirements.txt -c constraints.txt
	touch $@

# setuptools builds in ./build and reuses it: a module deleted from the source would come back
install: $(VENV)/.requirements
	rm -rf build
	$(BIN)/pip install --quiet --no-deps --force-reinstall .

# The main job: the default sweep (track_node + sweep_node as separate processes over DDS).
run: install
	mkdir -p $(OUT)
	$(BIN)/railpad-sim sweep --out $(OUT) --force
	@echo "wrote $(OUT)/sweep.mcap, $(OUT)/receptance.png and $(OUT)/receptance.csv"

# pytest's exit code 5 (no tests collected) is a failure here, never a silent pass.
# TEST_WORKERS pytest-xdist processes, a test file each at a time (module fixtures stay whole),
# each on its own ROS domain (test/conftest.py); most of the suite waits on DDS and on nodes.
TEST_WORKERS ?= 2
PYTEST_ARGS ?=
# `pytest` (not `python -m pytest`): the tests import the *installed* package, whose numba
# cache `railpad-sim warm-up` (run first, by test/conftest.py) has just filled; the source tree's
# own cache would be cold in a fresh clone and every in-process test would compile again.
test: install
	$(BIN)/pytest -q -n $(TEST_WORKERS) --dist loadfile --durations=25 $(PYTEST_ARGS) test; \
	rc=$$?; if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests" >&2; exit 1; fi; exit $$rc

# The ROS-free unit tests only (marker `unit`: no node, no installed executable), in process.
test-fast: install
	$(BIN)/pytest -q -m "unit and not slow" -n $(TEST_WORKERS) --durations=10 test; \
	rc=$$?; if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests" >&2; exit 1; fi; exit $$rc

# `make test` LOADED_RUNS times in a row beside a CPU-bound process on one core (bench/cpu_load.py):
# the suite must not depend on the machine's speed.
LOADED_RUNS ?= 3
test-loaded: install
	$(BIN)/python bench/cpu_load.py --runs $(LOADED_RUNS) -- $(MAKE) --no-print-directory test VENV=$(VENV)

# Compile the numba kernels now (numba caches them beside the installed package).
warm-up: install
	$(BIN)/railpad-sim warm-up

# The verification report (docs/verification/index.md): every case against its reference;
# exit code 1 if one fails. verify-tiny is the CI size (also run by the test suite).
VERIFY_OUT ?= docs/verification
verify: install
	$(BIN)/railpad-sim verify --out $(VERIFY_OUT) --size full

verify-tiny: install
	$(BIN)/railpad-sim verify --out $(OUT)/verification --size tiny

# ruff over the tree: pyflakes, pycodestyle, import order, bugbear, pyupgrade (ruff.toml);
# import-linter: the layers and forbidden imports of .importlinter
lint: install
	$(BIN)/ruff check .
	$(BIN)/lint-imports

# mypy over the package (mypy.ini: check_untyped_defs; third-party packages without types as Any)
typecheck: install
	$(BIN)/mypy

# Prints figures and ratios against a baseline measured in the same run; asserts nothing.
# Ends with one Markdown table of the headline figures (bench/summary.py; README.md's table).
BENCH_ROWS := $(OUT)/bench_summary.jsonl
bench: install
	mkdir -p $(OUT) && rm -f $(BENCH_ROWS)
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_stepper.py
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_system.py
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_node.py
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_models.py
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_pass.py
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_window.py --repeats 3
	$(BIN)/python bench/summary.py $(BENCH_ROWS)

bench-tiny: install
	mkdir -p $(OUT) && rm -f $(BENCH_ROWS)
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_stepper.py --tiny
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_system.py --tiny
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_node.py --tiny
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_models.py --tiny
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_pass.py --tiny
	RAILPAD_BENCH_SUMMARY=$(BENCH_ROWS) $(BIN)/python bench/bench_window.py --tiny
	$(BIN)/python bench/summary.py $(BENCH_ROWS)

# Nonlinear pads: receptance at P0 = 50 kN for P1 = 1, 10, 30 kN beside the linearised curve.
figure-nonlinear: install
	mkdir -p $(OUT)
	$(BIN)/railpad-sim receptance --method time --pad-model nonlinear --load 50e3 \
	    --amplitude 1e3 10e3 30e3 --freq 10:100:10 125:1000:25 \
	    --csv $(OUT)/nonlinear_receptance.csv --plot $(OUT)/nonlinear_receptance.png

clean:
	rm -rf build install log *.egg-info $(OUT)
