# afp_drake: two commands for a fresh machine (Python 3.11, pip, gcc):
#   make demo   installs into .venv and runs the main job on the bundled defaults
#   make test   installs into .venv (with dev extras) and runs the quick test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# The quick suite's worker processes (pytest-xdist; one test file per worker at a time).
TEST_WORKERS ?= 2

.PHONY: demo test test-slow lint format bench reproduce reproduce-real robustness window ply compaction-check notebook mutate constraints clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dev]'
	# Compile the numba kernels once (about 10 s) into their on-disk cache, so that no
	# run pays it: build a Scenario II run and step it 20 ms (every kernel is called).
	$(BIN)/python -c "from afp_drake.sim.presets import preset; from afp_drake.sim.simulation import AfpSimulation; AfpSimulation(preset('II', 3, 'pid-nn')).simulator.AdvanceTo(0.02)"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/afp-drake simulate --out results/demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile
	AFP_QUICK=1 $(BIN)/python -m pytest -q -n $(TEST_WORKERS) -p no:cacheprovider --nbmake notebooks

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

bench: $(STAMP)
	for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

mutate: $(STAMP)
	$(BIN)/python tests/mutation/run.py

notebook: $(STAMP)
	$(BIN)/jupyter lab notebooks

reproduce: $(STAMP)
	$(BIN)/afp-drake reproduce --out results/reproduce --jobs 2

# The robustness study (docs/results.md "Robustness"): 16 cases x 4 controllers, 10 s each, on Dask (~15 min).
robustness: $(STAMP)
	$(BIN)/afp-drake robustness --scenario II --test 3 \
		--controllers pid,pid-tuned,pid-nn,pid-nn-lyapunov --out results/robustness --workers 2

# The paper's experiments on the real cell (docs/results.md "The real cell", ~25 min).
reproduce-real: $(STAMP)
	$(BIN)/afp-drake reproduce --cell real --out results/reproduce-real --jobs 2

# The process window (docs/results.md "The process window"): feed 10-100 mm/s x f_d 10-50 N,
# one pass each, PID+NN and the tuned PID, on the ideal and the real cell (~25 min); the
# real cell commissioned once, its points laid on what that found.
WINDOW_GRID = --grid trajectory.feed_rate=0.01,0.025,0.05,0.1 --grid controller.f_d=10,25,50
window: $(STAMP)
	$(BIN)/afp-drake commission --cell real --out results/commission-real --quiet
	for c in pid-nn pid-tuned; do \
		$(BIN)/afp-drake sweep --scenario II --test 3 --controller $$c $(WINDOW_GRID) \
			--out results/window-ideal-$$c || exit 1; \
		$(BIN)/afp-drake sweep --scenario II --test 3 --controller $$c --cell real \
			--config results/commission-real/identified.yaml --set commission.enabled=false \
			$(WINDOW_GRID) --out results/window-real-$$c || exit 1; done

# The bundled blade's whole ply (docs/ply.md, README "Results"): its 41 courses laid by PID/PI + NN
# and by PID/PI, each course its own run on Dask, and judged as laid (~40 min each here).
ply: $(STAMP)
	for c in pid-nn pid; do \
		$(BIN)/afp-drake ply --controller $$c --out results/ply-$$c --workers 2 || exit 1; done

# Drake's hydroelastic roller against a hyperelastic FE roller (felupe) and a published case
# (docs/compaction_check.md; about 1 min).
compaction-check: $(STAMP)
	$(BIN)/afp-drake compaction-check --out results/compaction-check

# Refresh constraints.txt (the tested versions make and CI install): a fresh venv with the
# newest releases pyproject.toml admits, frozen. Run `make test` on the result before committing.
constraints:
	rm -rf .venv-constraints
	$(PYTHON) -m venv .venv-constraints
	.venv-constraints/bin/python -m pip install --quiet --upgrade pip
	.venv-constraints/bin/python -m pip install --quiet -e '.[dev]'
	{ sed -n '1,3p' constraints.txt; .venv-constraints/bin/python -m pip freeze --exclude-editable | sort -f; } > constraints.new
	mv constraints.new constraints.txt
	rm -rf .venv-constraints

clean:
	rm -rf $(VENV) results .pytest_cache .ruff_cache cache
