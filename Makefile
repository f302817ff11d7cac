# cosimshaft — the two entry points a newcomer needs: `make run` and `make test`.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
TSTAMP  := $(VENV)/.installed-test
FMUDIR  := build/fmus
OUT     := out

.PHONY: run test test-slow build sysdeps bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	touch $@

$(TSTAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@ $(STAMP)

# Debian packages the tests need: libtbb12 (ecospy), gcc-mingw-w64-x86-64 (win64 FMU binaries).
sysdeps:
	@bash .ci/sysdeps.sh

build: $(STAMP)
	$(BIN)/cosimshaft build --out $(FMUDIR)

run: build
	$(BIN)/cosimshaft run --fmus $(FMUDIR) --out $(OUT)

test: sysdeps $(TSTAMP)
	$(BIN)/cosimshaft build --out $(FMUDIR)
	COSIMSHAFT_TEST_FMUS=$(FMUDIR) $(BIN)/python -m pytest -q

# the long runs behind -m slow (CI runs them after `make test`)
test-slow: sysdeps $(TSTAMP)
	$(BIN)/cosimshaft build --out $(FMUDIR)
	COSIMSHAFT_TEST_FMUS=$(FMUDIR) $(BIN)/python -m pytest -q -m slow

bench: build
	$(BIN)/python bench/bench_master.py

clean:
	rm -rf build $(OUT)
