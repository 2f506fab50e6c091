# make demo: set up .venv and verify the worked examples.   make test: set up .venv with test extras and run pytest.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip

.PHONY: demo test bench clean

$(VENV)/.core: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -e .
	touch $@

$(VENV)/.test: pyproject.toml $(VENV)/.core
	$(PIP) install -q -e ".[test]"
	touch $@

demo: $(VENV)/.core
	$(VENV)/bin/gsr-sym demo

test: $(VENV)/.test
	$(PY) -m pytest -q

bench: $(VENV)/.test
	$(PY) benchmarks/bench_verify.py
	$(PY) benchmarks/bench_gsr_bench.py

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis build dist
