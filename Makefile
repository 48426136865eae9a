# Two commands do all set-up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# test: pytest, hypothesis, playwright; window: pygame, for --projector window:N and its tests (which skip without Xvfb)
EXTRAS ?= test,window

.PHONY: demo test bench schema clean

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

# the printer profile's JSON Schema for editors, made from fab/printer_profile.py's table (tests/fab check it)
schema: $(STAMP)
	$(PY) -c 'from fab.printer_profile import json_schema_text; print(json_schema_text(), end="")' \
		> docs/printer-profile.schema.json.tmp
	mv docs/printer-profile.schema.json.tmp docs/printer-profile.schema.json

clean:
	rm -rf $(VENV) demo-out
