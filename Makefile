# Two commands for a newcomer: `make demo` (the main job on the bundled corpus) and `make test`.
# Each creates the virtual environment in .venv on first use.
VENV ?= .venv
PY := $(VENV)/bin/python
TAGE := $(VENV)/bin/tage
export HF_HUB_OFFLINE := 1
export TRANSFORMERS_OFFLINE := 1

.PHONY: venv demo test test-all bench clean

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch first, pinned: this exact CPU build is what the project is tested with (a looser pin pulls CUDA)
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[all,test]'
	touch $@

demo: venv
	bash scripts/demo.sh

test: venv
	$(PY) -m pytest -q

test-all: venv
	$(PY) -m pytest -q -m ''

# The self-contained benchmarks (they make their own data); the model, agreement, calibration and
# pre-annotation ones take a model or corpora as arguments (see each docstring and benchmarks/RESULTS.md).
bench: venv
	for b in validate split alfred_import annotator; do $(PY) benchmarks/bench_$$b.py || exit 1; done

clean:
	rm -rf $(VENV) demo-output .pytest_cache .hypothesis
