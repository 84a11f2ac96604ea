# The two set-up commands of the README: `make demo` and `make test`.
VENV := .venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=

.PHONY: demo test bench lint readme venv venv-test clean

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

# Regenerate the README's tables of node parameters and command options from the code
# (after adding a parameter or an option; test/test_readme.py fails until this is run).
readme: venv
	$(PY) -m i2c_ros.cli readme

clean:
	rm -rf $(VENV) build install log .pytest_cache
