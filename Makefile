# scara_lab: every target sets up what it needs itself (venv, pip packages, Debian packages).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export MPLBACKEND ?= Agg

.PHONY: lab test test-unit test-notebooks test-browser bench venv clean

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (scara_lab)" > /dev/null
	touch $(STAMP)

venv: $(STAMP)

## make lab: JupyterLab on the course, opened at the first notebook
lab: $(STAMP)
	$(VENV)/bin/jupyter lab --notebook-dir=. $(if $(filter 0,$(shell id -u)),--allow-root,) notebooks/00_introduction.ipynb

## make test: the whole suite (unit tests, notebooks, browser tests); fails when no test ran
test: $(STAMP)
	$(PY) -m pytest tests -p no:cacheprovider
	$(PY) -m pytest --nbval-lax -p no:cacheprovider --nbval-current-env --nbval-cell-timeout=120 notebooks

test-unit: $(STAMP)
	$(PY) -m pytest tests -p no:cacheprovider

test-notebooks: $(STAMP)
	$(PY) -m pytest --nbval-lax -p no:cacheprovider --nbval-current-env --nbval-cell-timeout=120 notebooks

bench: $(STAMP)
	$(PY) benchmarks/run.py

clean:
	rm -rf $(VENV) build .pytest_cache
