# The two set-up commands of the README: `make demo` and `make test`.
VENV := .venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=

.PHONY: demo test bench lint readme venv venv-test clean peer-crocoddyl

venv:
	scripts/setup-venv.sh

venv-test:
	scripts/setup-venv.sh --test

demo: venv
	$(VENV)/bin/i2c-ros demo --task pendulum

test: venv-test
	scripts/run-tests.sh $(PYTEST_ARGS)

bench: venv
	$(VENV)/bin/i2c-ros bench

lint: venv-test
	$(VENV)/bin/ruff check i2c_ros test launch setup.py

# Regenerate the reference tables of docs/nodes.md (node parameters, topics) and docs/cli.md
# (command options) from the code (after adding one; test/test_readme.py fails until then).
readme: venv
	$(PY) -m i2c_ros.cli readme

# crocoddyl's BoxFDDP beside i2c and iLQR on the UR5 reach, in its own environment
# (.venv-peer-crocoddyl; docs/results/limits.md, "Peer: crocoddyl BoxFDDP").
peer-crocoddyl: venv
	scripts/peers/run-crocoddyl.sh

clean:
	rm -rf $(VENV) build install log .pytest_cache
