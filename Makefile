# Two commands for a newcomer: `make demo` (run it) and `make test` (test it).
# Both create the local virtualenv .venv on first use and install the pinned dependencies.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat requirements.txt constraints.txt setup.py | cksum | cut -d' ' -f1)
# Each run gets its own DDS domain and stays on loopback, so parallel runs never hear each other.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export PYTHONPATH := $(CURDIR)$(if $(PYTHONPATH),:$(PYTHONPATH))

.PHONY: venv demo test host-tools bench mutation clean

venv: $(STAMP)

$(STAMP): requirements.txt constraints.txt setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==26.3
	$(PY) -m pip install --quiet -r requirements.txt -c constraints.txt
	# The package itself, editable: its executables (stability_analyze, ...) in $(VENV)/bin,
	# importable from any directory, and the code of this checkout.
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	rm -f $(VENV)/.installed-*
	touch $@

## Run sim_node + monitor_node with the default CRB 15000 parameters and show /stability live
## (Ctrl-C stops). Extra ROS arguments: make demo ARGS="--ros-args -p voltage_profile:=chirp"
demo: $(STAMP)
	$(PY) -m crb_stability.ros.bringup --view $(ARGS)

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
## of CI: hours for every module on 2 cores. Runs in a copy of the tree (build/mutation). A
## subset: make mutation MUTANTS='crb_stability.dynamics*'; against some tests only (a lower
## bound of the score, much faster): MUTATION_TESTS='test/test_fuzzy.py test/test_fis.py'.
## Prints killed / survived / score per module; results and equivalents: doc/mutation.md.
MUTATION_DIR := build/mutation
mutation: $(STAMP)
	$(PY) -m pip install --quiet -r requirements-dev.txt -c constraints.txt
	rm -rf $(MUTATION_DIR) && mkdir -p $(MUTATION_DIR)
	git ls-files -z --cached --others --exclude-standard | xargs -0 cp --parents -t $(MUTATION_DIR)
	[ -z "$(MUTATION_TESTS)" ] || $(PY) -c "import re, sys; p = sys.argv[1]; s = open(p).read(); \
	  open(p, 'w').write(re.sub(r'(pytest_add_cli_args_test_selection=\n)(    .*\n)+', \
	  lambda m: m.group(1) + ''.join(f'    {t}\n' for t in sys.argv[2:]), s))" \
	  $(MUTATION_DIR)/setup.cfg $(MUTATION_TESTS)
	cd $(MUTATION_DIR) && PYTHONPATH= $(abspath $(VENV))/bin/mutmut run --max-children 2 \
	  $(foreach m,$(MUTANTS),'$(m)') > /dev/null || true
	cd $(MUTATION_DIR) && $(abspath $(VENV))/bin/mutmut results --all true | awk -F': ' \
	  '$$2 != "not checked" { split($$1, part, ".x"); m = part[1]; gsub(/ /, "", m); n[m]++; \
	    if ($$2 == "killed") k[m]++; else if ($$2 == "timeout") t[m]++; else s[m]++ } \
	    END { printf "%-28s %8s %8s %8s %8s %7s\n", "module", "mutants", "killed", "timeout", \
	    "survived", "score"; for (m in n) printf "%-28s %8d %8d %8d %8d %6.1f%%\n", m, n[m], \
	    k[m], t[m], s[m], 100 * (k[m] + t[m]) / n[m] }'

clean:
	rm -rf $(VENV) build install log .pytest_cache
