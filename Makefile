# One entry point per job; each target sets itself up in .venv on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: quickstart test lint install clean studies system-deps

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP) system-deps

## Debian/Ubuntu packages that off-screen rendering (VTK through EGL, Mesa's software driver)
## and the browser tests (Chromium, driven by Playwright) need; installed only when missing, with
## apt-get as root. Elsewhere: a one-line note (README).
RENDER_DEBS := libegl1 libegl-mesa0 libgl1-mesa-dri chromium
system-deps:
	@command -v dpkg-query >/dev/null || exit 0; \
	missing=$$(for p in $(RENDER_DEBS); do \
		dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'ok installed' || echo $$p; done); \
	[ -z "$$missing" ] && exit 0; \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		echo "installing for off-screen rendering: $$missing"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	else \
		echo "note: off-screen rendering needs $$missing (sudo apt-get install $$missing); rendering tests skip without them"; \
	fi

## The main job: run the embedded default config, write its report to runs/quickstart/report
## and print its numbers beside the committed reference report (reports/quickstart, which only
## `make study-quickstart` rewrites).
quickstart: $(STAMP) system-deps
	$(BIN)/nlpik run --out runs/quickstart --report runs/quickstart/report --compare reports/quickstart

## The committed reference report of the quickstart (what `make quickstart` compares against).
study-quickstart: $(STAMP)
	$(BIN)/nlpik run --out runs/quickstart-reference --report reports/quickstart

## The whole test suite.
test: $(STAMP) system-deps
	$(BIN)/python -m pytest

## Lint rules and layout (pyproject.toml [tool.ruff]); `ruff format src tests experiments` fixes layout.
LINTED := src tests experiments
lint: $(STAMP)
	$(BIN)/ruff check $(LINTED)
	$(BIN)/ruff format --check $(LINTED)

## One study: experiments/NAME/run.py if it exists, else its config.toml through nlpik run.
study-%: $(STAMP)
	@if [ -f experiments/$*/run.py ]; then \
		$(BIN)/python experiments/$*/run.py; \
	else \
		$(BIN)/nlpik run experiments/$*/config.toml --out runs/$* --report reports/$*; \
	fi

STUDIES := fair comparison scaling unreachable constraints direct_manipulation arm_protocol motion drag_rate whole_body

## Every shipped study (reports/NAME/ for each); long: see each experiments/NAME/README.md.
studies: $(addprefix study-,$(STUDIES))

clean:
	rm -rf $(VENV) runs
