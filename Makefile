# Two commands for a newcomer: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
BASE   := $(VENV)/.installed-base
STAMP  := $(VENV)/.installed-dev
# The exact versions the suite passes with (every extra, Python 3.11 on Linux x86-64),
# made by `make lock` (uv pip compile) and used as pip constraints by every install here.
LOCK   := requirements/constraints.txt
# `make test-latest`: the newest releases pyproject allows, in an environment of their own.
LATEST := .venv-latest
# The extras the README walkthrough uses right after `make demo` (its MDF4 step).
DEMO_EXTRAS := mdf
TEST_EXTRAS := dev,mdf,app,docs
# Small dense solves dominate: BLAS threads only add contention on 2 cores.
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: demo test lint typecheck unit env clean browser reproduction docs fuzz lock test-latest

# The demo needs the runtime dependencies and the walkthrough's extra; the tests add the rest.
$(BASE): pyproject.toml $(LOCK)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -c $(LOCK) -e '.[$(DEMO_EXTRAS)]'
	touch $(BASE)

$(STAMP): $(BASE)
	$(PY) -m pip install -q -c $(LOCK) -e '.[$(TEST_EXTRAS)]'
	touch $(STAMP)

# Regenerate the lock from pyproject.toml: the newest releases it allows today, for
# Python 3.11 on Linux x86-64 (then run `make test` and commit the file if it passes).
lock: $(BASE)
	$(PY) -m pip install -q 'uv>=0.5'
	$(VENV)/bin/uv pip compile pyproject.toml --all-extras --python-version 3.11 \
	  --python-platform x86_64-unknown-linux-gnu --no-header --quiet -o $(LOCK).new
	{ echo "# The exact versions vvtlab's suite passes with: regenerate with 'make lock'"; \
	  echo "# (uv pip compile pyproject.toml --all-extras, Python 3.11, Linux x86-64)."; \
	  cat $(LOCK).new; } > $(LOCK) && rm -f $(LOCK).new

# The suite on the newest releases pyproject allows (no lock), in $(LATEST); the
# versions it ran with are printed first and kept in $(LATEST)/versions.txt.
test-latest: browser
	test -x $(LATEST)/bin/python || $(PYTHON) -m venv $(LATEST)
	$(LATEST)/bin/python -m pip install -q --upgrade pip
	$(LATEST)/bin/python -m pip install -q --upgrade --upgrade-strategy eager -e '.[$(TEST_EXTRAS)]'
	$(LATEST)/bin/python -m pip freeze --exclude-editable > $(LATEST)/versions.txt
	@echo "test-latest: newest releases installed:"; \
	  grep -iE '^(numpy|scipy|control|matplotlib|pandas|panel|bokeh|asammdf|pyarrow|dask|pytest)==' \
	  $(LATEST)/versions.txt | tr '\n' ' '; echo
	$(LATEST)/bin/pytest -q -n 2 --durations=10

env: $(STAMP)

demo: $(BASE)
	$(VENV)/bin/vvtlab demo -o demo-output

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests $(wildcard benchmarks)

typecheck: $(STAMP)
	$(VENV)/bin/mypy

unit: $(STAMP)
	$(VENV)/bin/pytest -q -n 2 --durations=15

test: browser lint typecheck unit

# Debian's chromium for the workbench's browser test (tests/test_app_browser.py):
# installed when absent and we are root with apt-get; never fails `make test`
# (without it the browser test skips and says why).
browser:
	@if command -v chromium >/dev/null 2>&1 || [ -x /usr/bin/chromium ]; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "installing Debian's chromium for the browser test"; \
	  { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium; } \
	    >/dev/null 2>&1 || echo "could not install chromium; the browser test will skip"; \
	else echo "chromium is absent and cannot be installed here; the browser test will skip"; \
	fi

# Regenerate docs/reproduction.md (and its figures) from a full `vvtlab reproduce all` run.
reproduction: $(STAMP)
	mkdir -p build
	$(VENV)/bin/vvtlab reproduce all -o build/reproduction --docs docs

# The API reference site (mkdocs-material + mkdocstrings, numpydoc docstrings) in build/site;
# --strict turns every warning into an error.
DOCS_STAMP := $(VENV)/.installed-docs
$(DOCS_STAMP): $(BASE)
	$(PY) -m pip install -q -c $(LOCK) -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -f mkdocs.yml

# Byte-mutation fuzzing of every reader (issue 16): 3000 cases per format, counts printed.
fuzz: $(STAMP)
	$(PY) benchmarks/fuzz.py --cases $(or $(CASES),3000)

clean:
	rm -rf $(VENV) $(LATEST) demo-output build *.egg-info
