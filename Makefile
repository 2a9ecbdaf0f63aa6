# Two commands for a newcomer: `make demo` (run it) and `make test` (test it).
# Both create the local virtualenv .venv on first use and install the pinned dependencies.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat requirements.txt constraints.txt | cksum | cut -d' ' -f1)
# Each run gets its own DDS domain and stays on loopback, so parallel runs never hear each other.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export PYTHONPATH := $(CURDIR)$(if $(PYTHONPATH),:$(PYTHONPATH))

.PHONY: venv demo test host-tools bench mutation clean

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
test: $(STAMP) host-tools
	$(PY) -m pytest

## The multi-host tests (test/test_hosts.py) lose packets with nftables: Debian's package,
## installed when we are root with apt; without it those tests skip and say why.
host-tools:
	@command -v nft >/dev/null 2>&1 || [ "$$(id -u)" != 0 ] || ! command -v apt-get >/dev/null \
	  || apt-get install -y --no-install-recommends nftables >/dev/null 2>&1 \
	  || (apt-get update -qq && apt-get install -y --no-install-recommends nftables >/dev/null) \
	  || echo 'nftables not installed: the multi-host tests will skip'

## Run the benchmarks, a 10-minute soak last (not part of CI). Skip the soak:
## make bench ARGS="--soak-minutes 0"
bench: $(STAMP)
	$(PY) -m bench.run_all $(ARGS)

## Mutation testing of the core modules against the core tests (setup.cfg [mutmut]); not part
## of CI: hours for every module on 2 cores. A subset: make mutation MUTANTS='crb_stability.dynamics*'
## Prints killed / survived / score per module; results and equivalents: doc/mutation.md.
mutation: $(STAMP)
	$(PY) -m pip install --quiet -r requirements-dev.txt -c constraints.txt
	rm -rf mutants
	$(VENV)/bin/mutmut run --max-children 2 $(MUTANTS) > /dev/null || true
	$(VENV)/bin/mutmut results --all true | awk -F': ' '$$2 != "not checked" { \
	    split($$1, part, ".x"); m = part[1]; gsub(/ /, "", m); n[m]++; \
	    if ($$2 == "killed" || $$2 == "timeout") k[m]++; else if ($$2 == "survived") s[m]++ } \
	    END { printf "%-32s %8s %8s %8s %8s\n", "module", "mutants", "killed", "survived", "score"; \
	    for (m in n) printf "%-32s %8d %8d %8d %7.1f%%\n", m, n[m], k[m], s[m], 100 * k[m] / n[m] }'

clean:
	rm -rf $(VENV) build install log .pytest_cache
