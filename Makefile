# MINID Workbench: `make app` serves the apps, `make test` runs every test.
PY ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PORT ?= 8866
IDLE ?= 600
MAX_SOLVE ?= 60
CONSTRAINTS := requirements/constraints.txt

.PHONY: help venv app serve test test-fast lab book docs lint fix bench bench-quick bench-deps surrogates lock clean

help:
	@echo "make app     serve the workbench apps with voila on http://localhost:$(PORT) (this machine only)"
	@echo "make serve TOKEN=...   serve them to a class on every interface (IDLE=600 MAX_SOLVE=60 PORT=8866)"
	@echo "make test    run the whole test suite (notebooks and browser tests included)"
	@echo "make lab     open the notebooks in JupyterLab"
	@echo "make book    the course as a static site in build/book/ (every notebook run in quick mode)"
	@echo "make docs    the API reference (Sphinx) in build/docs/, warnings as errors"
	@echo "make lint    ruff check + format check;  make fix: apply formatting, strip notebooks"
	@echo "make bench   run the benchmark suite and the core benchmark (by hand, never in make test)"
	@echo "make bench-quick   a short benchmark suite (1 target per kind, 10 s limits)"

$(STAMP): pyproject.toml $(CONSTRAINTS)
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c $(CONSTRAINTS) -e ".[app,test,dev]"
	touch $(STAMP)

venv: $(STAMP)

app: $(STAMP)
	NSM_IDLE='$(IDLE)' $(BIN)/python -m voila --no-browser --port=$(PORT) --Voila.ip=127.0.0.1 \
		--Voila.config_file_paths=serve apps

# A class: token, culling of idle kernels, a preheated pool, limits in the kernels (serve/voila.py)
serve: $(STAMP)
	@test -n "$(TOKEN)" || { echo "make serve needs a token, e.g.:"; \
	  echo '  TOKEN=$$($(BIN)/python -c "import secrets; print(secrets.token_hex(16))") make serve'; \
	  exit 2; }
	@echo "serving on port $(PORT): open http://<this host>:$(PORT)/?token=<TOKEN>"
	@NSM_SERVED=1 NSM_TOKEN='$(TOKEN)' NSM_IDLE='$(IDLE)' NSM_MAX_SOLVE='$(MAX_SOLVE)' \
	  $(BIN)/python -m voila --no-browser --port=$(PORT) --Voila.config_file_paths=serve apps

# the notebooks run beside NSM_TEST_LOAD busy processes, as on a class server in a lab
NSM_TEST_LOAD ?= 2

# the tests run on JOBS pytest-xdist workers (JOBS=0: in this process); tests/conftest.py groups
# them (the load test, the notebooks, the browser tests, a module's fixtures: each on one worker)
# and hands the longest out first
JOBS ?= 2
XDIST = -n $(JOBS) --dist loadgroup --no-loadscope-reorder

test: $(STAMP)
	NSM_TEST_LOAD='$(NSM_TEST_LOAD)' $(BIN)/python -m pytest -q -ra $(XDIST)

# the library alone: no notebook, no browser, no test marked slow (over ~5 s)
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -ra $(XDIST) -m "not slow and not browser"

lab: $(STAMP)
	$(BIN)/python -m jupyter lab notebooks

book: $(STAMP)
	$(BIN)/python -m nsmlib.course.book --out build/book

# -E: every page read again (autodoc does not notice a module added to a package)
docs: $(STAMP)
	$(BIN)/python -m sphinx -W --keep-going -E -b html docs build/docs

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

fix: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .
	$(BIN)/nbstripout --keep-id notebooks/*.ipynb apps/*.ipynb

bench-deps: $(STAMP)
	$(BIN)/python -m pip install -q -c $(CONSTRAINTS) -r requirements/bench.txt

# BENCH_ARGS passes options through, e.g. make bench BENCH_ARGS="--long"
bench: bench-deps
	$(BIN)/python benchmarks/suite.py $(BENCH_ARGS)
	$(BIN)/python benchmarks/run.py

bench-quick: bench-deps
	$(BIN)/python benchmarks/suite.py --quick $(BENCH_ARGS)

surrogates: $(STAMP)
	$(BIN)/python -m nsmlib.surrogates.build

lock: $(STAMP)
	{ echo "# Exact versions that 'make' installs (pip -c). Regenerate: make lock"; \
	  $(BIN)/python -m pip freeze --exclude-editable | sed 's/+cpu$$//'; } > $(CONSTRAINTS)

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
