# kroco_ros: `make run` sets everything up and runs the live teaching graph;
# `make test` sets everything up and runs the tests. Nothing else is needed.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip --disable-pip-version-check -q

# Discovery never leaves this machine; every process started from here inherits it.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 57

.PHONY: setup run test bench clean dataset model figures
setup: $(VENV)/.kroco-installed

$(VENV)/.deps-installed: requirements.txt requirements-build.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -r requirements.txt -r requirements-build.txt
	touch $@

$(VENV)/.msgs-built: $(VENV)/.deps-installed $(wildcard msg_defs/*.xml msg_defs/*.txt msg_defs/msg/*.msg msg_defs/srv/*.srv)
	scripts/build_msgs.sh $(VENV)
	touch $@

$(VENV)/.kroco-installed: $(VENV)/.msgs-built setup.py package.xml
	$(PIP) install --no-deps --no-build-isolation -e .
	touch $@

run: setup
	$(VENV)/bin/kroco demo --params-file config/demo.yaml

test: setup
	$(PY) -m pytest

bench: setup
	$(PY) bench/bench_graph.py

clean:
	rm -rf build $(VENV) .pytest_cache
