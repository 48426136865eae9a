# Two commands do all set-up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# test: pytest, hypothesis, playwright; window: pygame, for --projector window:N and its tests (which skip without Xvfb)
EXTRAS ?= test,window

.PHONY: demo test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[$(EXTRAS)]'
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m examples.demo

test: $(STAMP)
	$(PY) -m pytest -q tests

bench: $(STAMP)
	$(PY) -m benchmarks.bench_flatten
	$(PY) -m benchmarks.bench_masks
	$(PY) -m benchmarks.bench_design

clean:
	rm -rf $(VENV) demo-out
