# The two set-up commands of the README: `make run` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test venv clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml setup.py $(wildcard fmu/native/*.c fmu/native/*.h)
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

venv: $(STAMP)

# Main job on the bundled data: the DOF audit of every bundled model, an
# inverse -> forward round trip of a generated reach per model, then the study's
# verification and validation over the 96 bundled (synthetic) trials.
run: venv
	$(BIN)/armrobot dof --all
	$(BIN)/armrobot roundtrip --all
	$(BIN)/armrobot verify --jobs 2 --out out/verify --force

test: venv
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) build *.egg-info
