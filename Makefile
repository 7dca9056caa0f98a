# Two commands on a fresh machine: `make test` and `make reproduce`.
# Both create .venv on first use and install the package with its dependencies.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
# A CPU build of PyTorch is installed before the package so that the package's torch range
# is already satisfied (a bare `torch` requirement would pull a multi-GB CUDA build). On a stock
# Linux machine PyPI's torch==2.13.0 is the CUDA build: `make TORCH_INDEX=https://download.pytorch.org/whl/cpu`
# takes PyTorch's CPU wheel index (README, "Install"). Empty by default: the machines of CI
# reach package registries only, where pip finds the CPU build on disk.
TORCH_SPEC ?= torch==2.13.0
TORCH_INDEX ?=
# The data directory: all 90 scans (../shared/data/matterport/raw) when present, else the two
# paper houses (../shared/data/houses/raw). Either holds house-I and house-II unchanged.
ALL_SCANS_DATA := $(abspath ../shared/data/matterport/raw)
HOUSES_DATA := $(abspath ../shared/data/houses/raw)
SHARED_DATA := $(if $(wildcard $(ALL_SCANS_DATA)),$(ALL_SCANS_DATA),$(HOUSES_DATA))
ifneq ($(wildcard $(SHARED_DATA)),)
export GVDN_DATA_DIR ?= $(SHARED_DATA)
endif
REPRODUCE_OUT ?= runs/reproduce
REPRODUCE_ARGS ?=

.PHONY: test reproduce install clean-venv

$(BIN)/.installed: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet "$(TORCH_SPEC)" $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX))
	$(BIN)/python -m pip install --quiet -e ".[test,web]"
	touch $@

install: $(BIN)/.installed

test: $(BIN)/.installed
	$(BIN)/python -m pytest

reproduce: $(BIN)/.installed
	$(BIN)/gvdn reproduce --out $(REPRODUCE_OUT) $(REPRODUCE_ARGS)

clean-venv:
	rm -rf $(VENV)
