# Two entry points on a fresh machine (see README):
#   make figures   install, then regenerate every figure of the paper grid (snakemake -j2)
#   make test      install, then lint, run the tests and the reduced CI grid
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install figures findings findings-extended findings-friction docs test lint pytest ci-grid bench-hopsy slurm-local

$(STAMP): environment-lock.txt pyproject.toml
	python3 -m venv $(VENV)
	@# pip byte-compiles each package on one core (33 of 66 s here); compileall does it on both
	$(VENV)/bin/pip install --quiet --no-compile --require-hashes -r environment-lock.txt
	$(PY) -m compileall -q -j 2 $(VENV)/lib > /dev/null
	$(VENV)/bin/pip install --quiet --no-deps --no-build-isolation -e .
	touch $@

install: $(STAMP)

figures: $(STAMP)
	$(VENV)/bin/snakemake -j2 --workflow-profile profiles/default

# docs/findings.md: the claims page of the paper grid under the paper preset (every case
# converged, every G error <= 0.005), regenerated from its results
findings: $(STAMP)
	$(VENV)/bin/snakemake -j2 --workflow-profile profiles/default --config preset=paper
	cp results/analysis/findings.md docs/findings.md

# docs/findings-extended.md: the same page for the extended grid (N = 60 and 80 added, the
# quick preset), from results/extended
findings-extended: $(STAMP)
	$(VENV)/bin/snakemake -j2 --workflow-profile profiles/default --configfile config/extended.yaml
	cp results/extended/analysis/findings.md docs/findings-extended.md

# docs/findings-friction.md: the page with the friction rows (config/friction.yaml on the paper
# grid, the quick preset), from results/
findings-friction: $(STAMP)
	$(VENV)/bin/snakemake -j2 --workflow-profile profiles/default --configfile config/friction.yaml
	cp results/analysis/findings.md docs/findings-friction.md

# the tables the docs quote from benchmarks/records/, and config/README.md from the schema
docs: $(STAMP)
	$(PY) benchmarks/render_docs.py

# the reduced grid through a real one-node SLURM cluster on this machine (root; opt-in)
slurm-local: $(STAMP)
	bash profiles/slurm-local/run.sh

lint: $(STAMP)
	$(VENV)/bin/ruff check .

pytest: $(STAMP)
	$(PY) -m pytest -n 2

ci-grid: $(STAMP)
	$(VENV)/bin/snakemake -j2 --workflow-profile profiles/default --configfile config/ci.yaml --quiet rules
	$(PY) -m hexresponse check-outputs --config config/ci.yaml
	@# a second run must find nothing to do
	$(VENV)/bin/snakemake -n --workflow-profile profiles/default --configfile config/ci.yaml 2>&1 | grep -q "Nothing to be done"

test: lint pytest ci-grid

# The outside peer for benchmarks/bench_hopsy.py, in a venv of its own so the
# project's lock stays free of hopsy and its dependencies (run by hand, never in CI).
HOPSY_VENV := .venv-hopsy
$(HOPSY_VENV)/.installed: environment-lock.txt benchmarks/requirements-hopsy.txt
	python3 -m venv $(HOPSY_VENV)
	$(HOPSY_VENV)/bin/pip install --quiet --require-hashes -r environment-lock.txt
	$(HOPSY_VENV)/bin/pip install --quiet -r benchmarks/requirements-hopsy.txt
	$(HOPSY_VENV)/bin/pip install --quiet --no-deps --no-build-isolation -e .
	touch $@

bench-hopsy: $(HOPSY_VENV)/.installed
	$(HOPSY_VENV)/bin/python benchmarks/bench_hopsy.py
