# granpois: every target sets itself up on a fresh machine (creates .venv and installs what it needs).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow validate docs bench bench-scaling bench-thesis speed-error bench-lammps bench-report install clean clean-cache sweep sweep-mass-flow test-slurm thesis thesis-report

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,plot,export,thesis]'
	touch $(STAMP)

install: $(STAMP)

## demo: run configs/demo.toml (2D channel; ~10 s once compiled) into runs/demo/, its tables (bin, vdf, spectrum)
## and their plots
demo: $(STAMP)
	$(BIN)/granpois run configs/demo.toml --force
	$(BIN)/granpois bin runs/demo -q
	$(BIN)/granpois vdf runs/demo -q
	$(BIN)/granpois spectrum runs/demo
	@echo "demo output: runs/demo/ (config.toml, run.h5, checkpoint.h5, log.txt, bin/vdf/spectrum tables)"
	@echo "plots:"
	$(BIN)/granpois plot runs/demo

## test: the test suite (~4 min; the longest physics check is behind the 'validate' marker)
test: $(STAMP)
	$(BIN)/python -m pytest -q

## test-slow: the long physics checks that make test leaves out (pytest -m validate; ~2 min)
test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m validate

## test-slurm: sweeps as SLURM job arrays on a real single-node SLURM started on localhost (root;
## installs Debian's slurm-wlm and munge if absent; about 1-2 minutes, plus the install)
test-slurm: $(STAMP)
	$(BIN)/python -m pytest -q -m slurm tests/test_slurm.py

## validate: every physics check against theory; writes docs/validation.md (about 4 minutes)
validate: $(STAMP)
	$(BIN)/granpois validate --report docs/validation.md

## docs: regenerate docs/config.md from the config's key table (granpois/config.py KEYS; seconds)
docs: $(STAMP)
	$(BIN)/python -m granpois.config_reference docs/config.md

## bench: engine speed on nine cases (periodic boxes, 2D channels, the thesis plates, duct and dense case;
## medians of 3 x 3 s), start-up and JIT times; writes bench/results/engine_speed.* and startup.json and
## regenerates docs/performance.md (about 3-4 minutes)
bench: $(STAMP)
	$(BIN)/python -m bench.engine_speed

## bench-scaling: ns per event and bytes per particle from N = 1e3 to 1e6, 2D and 3D periodic; into
## bench/results/scaling.* and docs/performance.md (about 2 minutes)
bench-scaling: $(STAMP)
	$(BIN)/python -m bench.scaling

## bench-thesis: the chapter-5 plates run (N = 123759, t = 225) on one core; into bench/results/thesis_run.*
## and docs/performance.md (up to 25 minutes: stopped at GRANPOIS_THESIS_MAX_S = 1500 s and extrapolated)
bench-thesis: $(STAMP)
	$(BIN)/python -m bench.thesis_run

## speed-error: statistical error against CPU time, and the bias of each speed knob (t_c, frame interval,
## N, bin width); into bench/results/speed_error.json, docs/speed_error.png, docs/performance.md (about 2-3 minutes)
speed-error: $(STAMP)
	$(BIN)/python -m bench.speed_error

## bench-lammps: granpois beside LAMMPS granular (soft-sphere DEM, PyPI wheel) on the same scenes: CPU to a 1 %
## error and DEM's bias at three stiffnesses; sets up its own .venv-lammps (wheels lammps, mpich); into
## bench/results/lammps.*, docs/lammps_speed_error.png and docs/lammps.md (about 10 minutes of CPU on one core;
## 20-30 minutes on the shared 2-core machine at load 6-9)
LMP_VENV := .venv-lammps
LMP_STAMP := $(LMP_VENV)/.installed
$(LMP_STAMP): pyproject.toml
	$(PYTHON) -m venv $(LMP_VENV)
	$(LMP_VENV)/bin/pip install --quiet --upgrade pip
	$(LMP_VENV)/bin/pip install --quiet -e '.[test,plot]' lammps==2025.7.22.4.0 mpich==5.0.2
	touch $(LMP_STAMP)

bench-lammps: $(LMP_STAMP)
	$(LMP_VENV)/bin/python -m bench.lammps

## bench-report: regenerate docs/performance.md from bench/results/ (seconds; measures nothing)
bench-report: $(STAMP)
	$(BIN)/python -m bench.report

## sweep: run an expanded sweep, each point run or resumed, then its tables: make -j2 sweep SWEEP=runs/NAME
SWEEP ?=
sweep: $(STAMP)
	@test -n "$(SWEEP)" || { echo "usage: make -j2 sweep SWEEP=runs/NAME (expand one first: granpois sweep CONFIG --out runs/NAME)" >&2; exit 2; }
	@test -f "$(SWEEP)/Makefile" || { echo "$(SWEEP): no sweep Makefile; expand the sweep first: $(BIN)/granpois sweep CONFIG --out $(SWEEP)" >&2; exit 2; }
	$(MAKE) -C "$(SWEEP)"

## sweep-mass-flow: Q against Kn for several beta_w (thesis Figs. 3.2-3.4, sized down: a few minutes on 2 cores)
sweep-mass-flow: $(STAMP)
	$(BIN)/granpois sweep configs/sweep_mass_flow.toml --out runs/sweep_mass_flow
	$(MAKE) -C runs/sweep_mass_flow
	@echo "table: runs/sweep_mass_flow/collect.csv (Q, Kn_enskog_mean, ... per point); state: $(BIN)/granpois status runs/sweep_mass_flow"

clean-cache:
	find granpois -name '*.nbi' -delete -o -name '*.nbc' -delete
	rm -rf granpois/engine/__pycache__/engine-*

clean: clean-cache
	rm -rf $(VENV) .pytest_cache

## thesis: the thesis-reproduction sweeps configs/thesis/ch*.toml (chapters 3-4 reduced, chapter 5's waves at the thesis'
## size: about an hour with make -j2 on a free 2-core AMD EPYC, 2026-12-19) into runs/thesis/<name>/, each point
## resumable, then docs/THESIS.md and docs/thesis/*.png (make -j2 thesis;
## THESIS_ONLY=ch4 runs only the configs whose names start so; make -k goes on past failed points; a larger t_end or
## collisions_per_particle in a config extends the points already run)
THESIS_ONLY ?= ch
THESIS_RUNS ?= runs/thesis
THESIS_NAMES := $(basename $(notdir $(wildcard configs/thesis/$(THESIS_ONLY)*.toml)))
thesis: $(addprefix thesis-sweep-,$(THESIS_NAMES))
	$(BIN)/python -m granpois.thesis --runs $(THESIS_RUNS)

thesis-sweep-%: $(STAMP)
	$(BIN)/granpois sweep configs/thesis/$*.toml --out $(THESIS_RUNS)/$* --extend
	-$(MAKE) -k -C $(THESIS_RUNS)/$*

## thesis-report: docs/THESIS.md and its figures from whatever points of runs/thesis/ are done (about 40 s; runs no simulation)
thesis-report: $(STAMP)
	$(BIN)/python -m granpois.thesis --runs $(THESIS_RUNS)
