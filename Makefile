# One entry point per job; each target sets itself up in .venv on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: quickstart test install clean studies

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dask,media,test]'
	touch $(STAMP)

install: $(STAMP)

## The main job: run the embedded default config and write its report.
quickstart: $(STAMP)
	$(BIN)/nlpik run --out runs/quickstart --report reports/quickstart

## The whole test suite.
test: $(STAMP)
	$(BIN)/python -m pytest

## One study: experiments/NAME/run.py if it exists, else its config.toml through nlpik run.
study-%: $(STAMP)
	@if [ -f experiments/$*/run.py ]; then \
		$(BIN)/python experiments/$*/run.py; \
	else \
		$(BIN)/nlpik run experiments/$*/config.toml --out runs/$* --report reports/$*; \
	fi

STUDIES := comparison scaling unreachable constraints direct_manipulation arm_protocol motion

## Every shipped study (reports/NAME/ for each); long: see each experiments/NAME/README.md.
studies: $(addprefix study-,$(STUDIES))

clean:
	rm -rf $(VENV) runs
