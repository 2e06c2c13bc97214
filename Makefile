# Two commands for a newcomer: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
BASE   := $(VENV)/.installed-base
STAMP  := $(VENV)/.installed-dev
# Small dense solves dominate: BLAS threads only add contention on 2 cores.
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: demo test lint typecheck unit env clean browser reproduction docs fuzz

# The demo needs only the runtime dependencies; the tests add the extras.
$(BASE): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -e .
	touch $(BASE)

$(STAMP): $(BASE)
	$(PY) -m pip install -q -e '.[dev,mdf,app,docs]'
	touch $(STAMP)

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
	$(PY) -m pip install -q -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -f mkdocs.yml

# Byte-mutation fuzzing of every reader (issue 16): 3000 cases per format, counts printed.
fuzz: $(STAMP)
	$(PY) benchmarks/fuzz.py --cases $(or $(CASES),3000)

clean:
	rm -rf $(VENV) demo-output build *.egg-info
