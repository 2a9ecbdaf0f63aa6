# Two commands for a newcomer: `make demo` (run it) and `make test` (test it).
# Both create the local virtualenv .venv on first use and install the pinned dependencies.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat requirements.txt constraints.txt | cksum | cut -d' ' -f1)
# Each run gets its own DDS domain and stays on loopback, so parallel runs never hear each other.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export PYTHONPATH := $(CURDIR)$(if $(PYTHONPATH),:$(PYTHONPATH))

.PHONY: venv demo test bench clean

venv: $(STAMP)

$(STAMP): requirements.txt constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==26.3
	$(PY) -m pip install --quiet -r requirements.txt -c constraints.txt
	rm -f $(VENV)/.installed-*
	touch $@

## Run sim_node + monitor_node with the default CRB 15000 parameters and show /stability live
## (Ctrl-C stops). Extra ROS arguments: make demo ARGS="--ros-args -p voltage_profile:=chirp"
demo: $(STAMP)
	$(PY) -m crb_stability.bringup --view $(ARGS)

## Run the whole test suite.
test: $(STAMP)
	$(PY) -m pytest

## Run the benchmarks, a 10-minute soak last (not part of CI). Skip the soak:
## make bench ARGS="--soak-minutes 0"
bench: $(STAMP)
	$(PY) -m bench.run_all $(ARGS)

clean:
	rm -rf $(VENV) build install log .pytest_cache
