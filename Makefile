# The two commands: `make demo` and `make test`. Each sets up .venv on a fresh machine first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.dipsim-installed

.PHONY: demo test validate paper contacts stress lint clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "dipsim needs Python >= 3.11"'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/dipsim info
	$(BIN)/dipsim run examples/demo.toml --out demo-run --threads 2
	$(BIN)/dipsim analyze demo-run
	$(BIN)/dipsim render demo-run --color speed
	$(BIN)/dipsim pair --out demo-run/pair --force
	@echo "demo: results in demo-run/ (analysis/summary.json, analysis/*.png, render/, pair/)"

test: $(STAMP) lint
	$(BIN)/python -m pytest -q

# The paper's study from scratch into runs/paper (resumable: run it again after an interruption),
# then its small results into results/paper with the report. Cost: docs/benchmarks.md.
paper: $(STAMP)
	$(BIN)/dipsim sweep examples/paper.toml --out runs/paper
	$(BIN)/dipsim report runs/paper --export results/paper

# The contact sensitivity study (issue #14, docs/contacts.md): each examples/contacts_*.toml into
# runs/contacts/NAME, its small results into results/contacts/NAME (resumable, like paper).
CONTACT_STUDIES := $(patsubst examples/contacts_%.toml,%,$(wildcard examples/contacts_*.toml))
contacts: $(STAMP)
	for s in $(CONTACT_STUDIES); do \
	  $(BIN)/dipsim sweep examples/contacts_$$s.toml --out runs/contacts/$$s && \
	  $(BIN)/dipsim report runs/contacts/$$s --export results/contacts/$$s || exit 1; \
	done

# The particle stress study (issue #23, docs/stress.md): examples/stress.toml into runs/stress and
# results/stress, then its checks examples/stress_{dt,size,seed}.toml into runs/stress_checks/NAME
# and results/stress-checks/NAME (resumable, like paper). Cost: docs/benchmarks.md.
STRESS_CHECKS := dt size seed
stress: $(STAMP)
	$(BIN)/dipsim sweep examples/stress.toml --out runs/stress
	$(BIN)/dipsim report runs/stress --export results/stress
	for s in $(STRESS_CHECKS); do \
	  $(BIN)/dipsim sweep examples/stress_$$s.toml --out runs/stress_checks/$$s && \
	  $(BIN)/dipsim report runs/stress_checks/$$s --export results/stress-checks/$$s || exit 1; \
	done

validate: $(STAMP)
	$(BIN)/python -m pytest -q --validate -m validate

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

clean:
	rm -rf $(VENV) build dist .pytest_cache
