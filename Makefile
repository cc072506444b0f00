# Two entry points a new user needs; each builds its own virtual environment from this project's files.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-readme fuzz explore lint bench bench-logging bench-sweep stores clean

$(STAMP): pyproject.toml setup.py $(wildcard netswarm/kernels_c/*)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/netswarm run scenarios/paper/fig4_sine_leaderless.toml --out out

test: $(STAMP)
	$(BIN)/python -m pytest

# Every README scenario run to completion (slow: about a minute), besides the suite's validation of them.
test-readme: $(STAMP)
	NETSWARM_SLOW_TESTS=1 $(BIN)/python -m pytest -q tests/test_readme.py

# The suite's fuzz test (tests/test_fuzz.py) as a longer campaign: random, not derandomized, examples.
FUZZ_EXAMPLES ?= 2000
fuzz: $(STAMP)
	NETSWARM_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(BIN)/python -m pytest -q tests/test_fuzz.py

# Every hypothesis property test with fresh random examples, many more of them (tests/conftest.py, "explore").
explore: $(STAMP)
	HYPOTHESIS_PROFILE=explore $(BIN)/python -m pytest -q -p no:cacheprovider

lint: $(STAMP)
	$(BIN)/ruff check netswarm tests analysis examples
	$(BIN)/mypy netswarm analysis examples/plugins/netswarm_example_plugins

bench: $(STAMP)
	$(BIN)/python analysis/bench.py

bench-logging: $(STAMP)
	$(BIN)/python analysis/bench_logging.py

bench-sweep: $(STAMP)
	$(BIN)/python analysis/bench_sweep.py

# Unpack the committed sweep stores (results/*.sqlite.gz) into out/figs/, keeping any store already there,
# so the figure scripts can read them and the sweeps resume from them (results/README.md).
stores:
	mkdir -p out/figs
	for f in results/*.sqlite.gz; do [ -e $$f ] || continue; \
	  t=out/figs/$$(basename $$f .gz); \
	  if [ -e $$t ]; then echo "$$t: kept (already there)"; \
	  else gunzip -c $$f > $$t.part && mv $$t.part $$t && echo "$$t: unpacked"; fi; \
	done

clean:
	rm -rf $(VENV) out .pytest_cache .mypy_cache .ruff_cache
