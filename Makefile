# scara_lab: every target sets up what it needs itself (venv, pip packages, Debian packages).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
PYTEST := $(PY) -m pytest -p no:cacheprovider
NBVAL  := --nbval-lax --nbval-current-env --nbval-cell-timeout=120
export MPLBACKEND ?= Agg

.PHONY: lab test test-unit test-notebooks test-browser test-book book figures bench chromium bubblewrap venv clean

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (scara_lab)" > /dev/null
	touch $(STAMP)

venv: $(STAMP)

## make lab: JupyterLab on the course, opened at the first notebook
lab: $(STAMP)
	$(VENV)/bin/jupyter lab $(if $(filter 0,$(shell id -u)),--allow-root,) notebooks/00_introduction.ipynb

## Debian's Chromium for the browser tests (installed when missing and we are root)
chromium:
	@if ! command -v chromium >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian's chromium for the browser tests"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium > /dev/null; \
	  else \
	    echo "chromium is missing and this is not root: the browser tests will skip"; \
	  fi; \
	fi

## Debian's bubblewrap, the sandbox of the homework grader (installed when missing and we are root)
bubblewrap:
	@if ! command -v bwrap >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian's bubblewrap for the grader's sandbox"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq bubblewrap > /dev/null; \
	  else \
	    echo "bubblewrap is missing and this is not root: the sandbox tests will skip"; \
	  fi; \
	fi

## make test: unit tests, browser tests, then every notebook under nbval; fails when no test ran
test: $(STAMP) chromium bubblewrap book
	$(PYTEST) tests
	SCARA_LAB_TEST=1 $(PYTEST) $(NBVAL) notebooks/*.ipynb notebooks/exercises instructor

test-unit: $(STAMP) bubblewrap
	$(PYTEST) tests -m "not browser"

test-notebooks: $(STAMP)
	SCARA_LAB_TEST=1 $(PYTEST) $(NBVAL) notebooks/*.ipynb notebooks/exercises instructor

test-browser: $(STAMP) chromium
	$(PYTEST) tests -m browser

## make book: the course as a static website in build/book/ (every notebook executed; MathJax
## from its pinned npm package, fetched once into build/vendor/). Open build/book/index.html.
book: $(STAMP)
	$(PY) book/build_book.py

## the built website in headless Chromium, served on 127.0.0.1 (tests/test_book.py)
test-book: book chromium
	$(PYTEST) tests/test_book.py

## make figures: the key figures as PNG and SVG for slides, in build/figures/
figures: $(STAMP)
	$(PY) book/figures.py --out build/figures

bench: $(STAMP)
	$(PY) benchmarks/run.py --markdown docs/benchmarks.md

clean:
	rm -rf $(VENV) build .pytest_cache
