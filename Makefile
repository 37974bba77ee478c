# The two set-up commands of the README: `make run` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

.PHONY: run test venv test-venv clean smoke-wheel docs bench run-fmu

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# `make run` needs armrobot and its dependencies; the test extras (OpenSim, pymoca, rumoca,
# libcosim, fmutool, Sphinx, ...) come with `make test` only.
$(STAMP): $(BIN)/python pyproject.toml setup.py $(wildcard plant/native/*.c plant/native/*.h)
	$(BIN)/python -m pip install --quiet -e .
	touch $(STAMP)

$(TEST_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(TEST_STAMP)

venv: $(STAMP)
test-venv: $(TEST_STAMP)

# Main job on the bundled data: the DOF audit of every bundled model, an
# inverse -> forward round trip of a generated reach per model, then the study's
# verification and validation over the 96 bundled (synthetic) trials.
run: venv
	$(BIN)/armrobot dof --all
	$(BIN)/armrobot roundtrip --all
	$(BIN)/armrobot verify --jobs 2 --out out/verify --force
	$(BIN)/armrobot verify --robot kinarm-exo --jobs 2 --out out/verify-kinarm-exo --force
	$(BIN)/python benchmarks/table4.py "own 4-link=out/verify" "12-link kinarm-exo=out/verify-kinarm-exo"

# The study's chains with their forward steps through FMUs (plant FMU + torque FMU in
# armrobot's master), Table 4 beside the in-process one: verify --via-fmu, about 2 min.
run-fmu: venv
	$(BIN)/armrobot verify --via-fmu --jobs 2 --out out/verify-via-fmu --force

# Before pytest, so that pytest's summary stays the last line of `make test`.
test: test-venv docs smoke-wheel
	$(BIN)/python -m pytest -q

# The documentation site (Sphinx + MyST: docs/*.md, the API and command-line reference generated
# from the docstrings and the argument parser) into build/docs/html (not committed); any warning
# (a broken link or anchor, a page in no table of contents, a docstring Sphinx cannot read) fails it.
docs: test-venv
	rm -rf build/docs
	$(BIN)/python -m sphinx -W --keep-going -q -b html docs build/docs/html
	@echo "documentation: build/docs/html/index.html"

# The wheel as a user installs it: built, put in a fresh venv outside the checkout with
# its declared dependencies, then dof --all, build-fmu, verify and fmpy from elsewhere.
smoke-wheel: test-venv
	$(BIN)/python tests/wheel_smoke.py

clean:
	rm -rf $(VENV) build *.egg-info

# Speed figures of the plant (in process, FMU, verify; OpenSim and MuJoCo beside; the standalone
# FMU in the C importer with no Python): not part of make test.
bench: test-venv
	$(BIN)/python benchmarks/suite.py
	$(BIN)/python benchmarks/cosim_speed.py
	$(BIN)/python benchmarks/standalone_fmu.py
	$(BIN)/python benchmarks/mujoco_4link.py
