# kroco_ros: `make run` sets everything up and runs the live teaching graph;
# `make test` sets everything up and runs the tests. Nothing else is needed.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip --disable-pip-version-check -q

# Discovery never leaves this machine; every process started from here inherits it.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 57

.PHONY: setup browser run test test-fast test-sim lint bench bench-deps clean data dataset model figures sample-bag
DATA   := src/kroco_ros/data
KROCO  := $(VENV)/bin/kroco
setup: $(VENV)/.kroco-installed

$(VENV)/.deps-installed: requirements.txt requirements-build.txt constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -r requirements.txt -r requirements-build.txt -c constraints.txt
	touch $@

$(VENV)/.msgs-built: $(VENV)/.deps-installed $(wildcard msg_defs/*.xml msg_defs/*.txt msg_defs/msg/*.msg msg_defs/srv/*.srv)
	scripts/build_msgs.sh $(VENV)
	touch $@

$(VENV)/.kroco-installed: $(VENV)/.msgs-built setup.py package.xml
	$(PIP) install --no-deps --no-build-isolation -e .
	touch $@

# The browser test's (tests/processes/test_console_web.py) Chromium and chromedriver, Debian's
# packages, installed where missing: as root (CI, a fresh machine) or through sudo.
browser:
	@if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then \
	  sudo=$$(test "$$(id -u)" = 0 || echo sudo); \
	  command -v apt-get >/dev/null || { echo 'make browser: no apt-get: install Chromium and chromedriver (/usr/bin/chromium, /usr/bin/chromedriver)' >&2; exit 1; }; \
	  $$sudo apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -qq --no-install-recommends chromium chromium-driver; \
	fi

run: setup
	$(VENV)/bin/kroco demo --params-file config/demo.yaml

# Every tier (tests/{core,sim,lint,ros,processes}), in parallel on every core (pytest-xdist;
# each worker on a ROS domain of its own, tests/conftest.py). What .ci/run calls.
test: setup browser
	$(PY) -m pytest -n auto

# The quick check while working: the pure core and the static checks.
test-fast: setup
	$(PY) -m pytest -n auto tests/core tests/lint

# The simulator's physics and teaching, for work on sim/ (also part of `make test`).
test-sim: setup
	$(PY) -m pytest -n auto tests/sim

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy
	$(VENV)/bin/pylint src/kroco_ros

# The shipped data, each reproducible by one command (see docs/simulation.md,
# docs/recognition.md, docs/bags.md). `make data` remakes dataset and model together.
data: dataset model

dataset: setup
	$(KROCO) simulate -o $(DATA)/kroco_sim.h5 --seed 0 --per-skill 100

model: setup
	$(KROCO) train $(DATA)/kroco_sim.h5 -o $(DATA)/default_model.npz

figures: setup
	$(KROCO) plot $(DATA)/kroco_sim.h5 -o docs/images/sim
	$(KROCO) evaluate $(DATA)/kroco_sim.h5 --figures docs/images

sample-bag: setup
	rm -rf bags/teaching_session bags/teaching_session_model.npz
	scripts/record_sample_bag.sh

# The benchmarks' peers (requirements-bench.txt: tslearn for bench_early.py), apart from
# `make setup` so the tests do not install them.
bench-deps: $(VENV)/.bench-deps-installed

$(VENV)/.bench-deps-installed: $(VENV)/.kroco-installed requirements-bench.txt constraints.txt
	$(PIP) install -r requirements.txt -r requirements-bench.txt -c constraints.txt
	touch $@

# Benchmarks print figures (they assert nothing about time); docs/benchmarks.md quotes them.
bench: setup bench-deps
	$(PY) bench/bench_graph.py --rate 1000 --duration 60
	$(PY) bench/bench_sim.py
	$(PY) bench/bench_recognition.py
	$(PY) bench/bench_replay.py
	$(PY) bench/bench_policy.py --random 50
	$(PY) bench/bench_early.py --plot docs/images/early_recognition.png

clean:
	rm -rf build $(VENV) .pytest_cache
