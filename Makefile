# granpois: every target sets itself up on a fresh machine (creates .venv and installs what it needs).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow validate bench install clean clean-cache

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

## demo: run configs/demo.toml (2D channel, a few seconds) into runs/demo/
demo: $(STAMP)
	$(BIN)/granpois run configs/demo.toml --force
	@echo "demo output: runs/demo/ (config.toml, run.h5, checkpoint.h5, log.txt)"

## test: the test suite (a few minutes; long physics runs are behind the 'slow' marker)
test: $(STAMP)
	$(BIN)/python -m pytest -q

## test-slow: the long physics runs only
test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

## validate: every physics check against theory; writes docs/VALIDATION.md (about 10-30 minutes)
validate: $(STAMP)
	$(BIN)/granpois validate --report docs/VALIDATION.md

## bench: events per second on the benchmark cases, with JIT compile times
bench: $(STAMP)
	$(BIN)/python -m bench.engine_speed

clean-cache:
	find granpois -name '*.nbi' -delete -o -name '*.nbc' -delete
	rm -rf granpois/engine/__pycache__/engine-*

clean: clean-cache
	rm -rf $(VENV) .pytest_cache
