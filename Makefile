# One entry point per job. `make install` builds .venv from the project's own files.
PY      := .venv/bin/python
PIP     := .venv/bin/pip
STAMP   := .venv/.installed

PROFILE ?= quick
JOBS    ?= 2
SEEDS_smoke := 0
SEEDS_quick := 0,1
SEEDS_paper := 0,1,2,3,4
SEEDS   ?= $(SEEDS_$(PROFILE))
# Where a user's own runs, tables and figures go (git-ignored); the committed reference is
# results/reference, changed only by `make update-reference`.
RESULTS ?= results
REFERENCE := results/reference
# The runs `make tables plots verdict compare` read (your own by default; output always goes
# to $(RESULTS), e.g. PROFILE=paper RUNS=results/reference/raw/paper for the committed cells).
RUNS ?= $(RESULTS)/raw/$(PROFILE)
# Extra overrides for the sweep, e.g. OVERRIDES="env=reacher" for one environment's cells.
OVERRIDES ?=
# PDFs carry no build date (matplotlib honours SOURCE_DATE_EPOCH): rebuilt figures are byte-equal.
export SOURCE_DATE_EPOCH ?= 0

.PHONY: help install wheel test test-slow test-slurm lint demo bench reproduce-table1 paper-protocol paper-tables paper-reference compare update-reference add-reference verdict tables plots figure4 clean-venv

$(STAMP): pyproject.toml requirements.lock
	python3.11 -m venv .venv || python3 -m venv .venv
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -c requirements.lock -e ".[dev]"
	touch $(STAMP)

help: ## this list (each target's `## ...` note on its rule line)
	@awk -F':.*## ' '/^[a-z][a-z0-9-]*:.*## / {printf "  make %-18s %s\n", $$1, $$2}' $(MAKEFILE_LIST)

install: $(STAMP) ## build .venv from pyproject.toml + requirements.lock

wheel: $(STAMP) ## erci's wheel in dist/, from a copy of the tree (pip install dist/erci-*.whl -c requirements.lock)
	$(PY) scripts/build_wheel.py --out dist

## The tests (default suite; slow tests are behind the `slow` marker).
# pytest-xdist workers: one per core (TEST_JOBS=0: one process); a file stays on one worker.
TEST_JOBS ?= auto
test: $(STAMP) lint ## ruff + the default test suite (over every core: TEST_JOBS=auto)
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadfile

test-slow: $(STAMP) ## the tests behind the slow marker
	$(PY) -m pytest -q -m slow

## The `slurm` tests on a throwaway single-node SLURM cluster (munge, mariadb + slurmdbd,
## slurmctld, slurmd on 127.0.0.1, state in a temporary directory; stopped afterwards).
## Installs the Debian packages when missing (needs root and apt). Time: the README's table.
test-slurm: $(STAMP) ## the slurm tests on a throwaway local SLURM cluster (root, apt)
	bash scripts/slurm/cluster.sh test

lint: $(STAMP) ## ruff only
	$(PY) -m ruff check erci tests scripts hydra_plugins

## The smallest real ERCI job, then its explanation: TD3-ERCI on Pendulum-v1, 60 episodes
## (conf/profile/demo.yaml), 4 real causal refreshes, then `python -m erci.explain` on the
## run (time: the README's table). A finished demo is not trained again.
DEMO_RUN := $(RESULTS)/raw/demo/pendulum/td3-erci/seed_0
demo: $(STAMP) ## a small ERCI run with real causal refreshes, then its explain report
	$(PY) -m erci.train algo=td3 buffer=erci env=pendulum profile=demo results_dir=$(RESULTS)/raw
	$(PY) -m erci.explain $(DEMO_RUN)
	@echo
	@echo "demo: done. Look at:"
	@echo "  $(DEMO_RUN)/episodes.csv          one row per episode: return, losses, ERCI's weight statistics"
	@echo "  $(DEMO_RUN)/causal_records.jsonl  one record per causal refresh: TSCFs, PAG, DAG, strengths"
	@echo "  $(DEMO_RUN)/explain/explain.md    the report of those refreshes, with its figures"
	@echo "Then:"
	@echo "  make test                the lint and the default test suite"
	@echo "  make tables plots RUNS=$(REFERENCE)/raw/quick    Tables 1-3 and figures of the committed quick runs (seconds)"
	@echo "  make reproduce-table1    the paper's Table 1 grid at the quick profile (80 runs), tables and figures"

## The paper's Table 1 grid at PROFILE (quick: the README's table says how long; paper: a cluster's job),
## JOBS parallel workers, into $(RESULTS)/raw/$(PROFILE) (git-ignored); finished cells are
## skipped, interrupted ones resume. Then tables + plots of these runs, then how they compare
## with the committed reference ($(REFERENCE)/raw/$(PROFILE)).
reproduce-table1: $(STAMP) ## the Table 1 grid at PROFILE (quick: 80 runs), tables, figures, compare
	$(PY) -m erci.train -m +experiment=table1 profile=$(PROFILE) seed=$(SEEDS) results_dir=$(RESULTS)/raw \
		hydra/launcher=joblib hydra.launcher.n_jobs=$(JOBS) $(OVERRIDES)
	$(MAKE) tables plots compare PROFILE=$(PROFILE) RESULTS=$(RESULTS) SEEDS=$(SEEDS) RUNS=$(RESULTS)/raw/$(PROFILE)

## The paper's protocol where two cores allow (1000 episodes, seeds 0-4): the 8 models and
## the ERCI placebo on PAPER_ENVS, one seed after another so that a partial sweep has every
## model at its first seeds; resumable (finished cells are skipped). Highway: add
## OVERRIDES=env.fast=true for highway-fast-v0. Finished cells go to the reference only by hand.
PAPER_ENVS ?= reacher
paper-protocol: $(STAMP) ## the paper protocol on PAPER_ENVS, seed-major, resumable
	for s in 0 1 2 3 4; do \
		$(PY) -m erci.train -m +experiment=table1 profile=paper seed=$$s env=$(PAPER_ENVS) \
			buffer=uniform,per,erci,perci,erci_placebo results_dir=$(RESULTS)/raw \
			hydra/launcher=joblib hydra.launcher.n_jobs=$(JOBS) $(OVERRIDES) || exit $$?; \
	done

## The committed paper cells' verdicts (with power), tables and figures over PAPER_TABLE_ENVS
## together (environments whose 50 cells are all committed) and each alone in <env>/, into
## $(RESULTS)/tables/paper and $(RESULTS)/figures/paper (replaced); paper-reference commits them.
PAPER_RUNS ?= $(REFERENCE)/raw/paper
PAPER_TABLE_ENVS ?= reacher,highway,humanoid,intersection
paper-tables: $(STAMP) ## rebuild the committed paper tables, figures and verdicts into RESULTS
	rm -rf $(RESULTS)/tables/paper $(RESULTS)/figures/paper
	$(PY) -m erci.analysis.verdict --runs $(PAPER_RUNS) --envs $(PAPER_TABLE_ENVS) --out $(RESULTS)/tables/paper/verdict
	$(PY) -m erci.analysis.tables --runs $(PAPER_RUNS) --envs $(PAPER_TABLE_ENVS) --out $(RESULTS)/tables/paper --seeds $(SEEDS_paper) \
		--verdict $(RESULTS)/tables/paper/verdict/verdict.csv $(if $(wildcard $(PILOT_TABLES)/verdict),--pilot $(PILOT_TABLES))
	$(PY) -m erci.analysis.plots --runs $(PAPER_RUNS) --envs $(PAPER_TABLE_ENVS) --tables $(RESULTS)/tables/paper --out $(RESULTS)/figures/paper
	for env in $$(echo $(PAPER_TABLE_ENVS) | tr , ' '); do \
		$(PY) -m erci.analysis.verdict --runs $(PAPER_RUNS)/$$env --out $(RESULTS)/tables/paper/$$env/verdict || exit $$?; \
		$(PY) -m erci.analysis.tables --runs $(PAPER_RUNS)/$$env --out $(RESULTS)/tables/paper/$$env --seeds $(SEEDS_paper) \
			--verdict $(RESULTS)/tables/paper/$$env/verdict/verdict.csv || exit $$?; \
	done

paper-reference: paper-tables ## make those the committed ones
	$(PY) -m erci.analysis.reference --add --runs $(PAPER_RUNS) --reference $(REFERENCE) --profile paper \
		--tables $(RESULTS)/tables/paper --figures $(RESULTS)/figures/paper

## Which cells of $(RESULTS) equal the committed reference, which differ and by how much.
compare: $(STAMP) ## how RESULTS' runs compare with the committed reference
	@if [ ! -d $(REFERENCE)/raw/$(PROFILE) ]; then \
		echo "compare: no committed reference for PROFILE=$(PROFILE) ($(REFERENCE)/raw/$(PROFILE)); nothing to compare with"; \
	else \
		$(PY) -m erci.analysis.compare --runs $(RUNS) --reference $(REFERENCE)/raw/$(PROFILE); \
	fi

update-reference: $(STAMP) ## make RESULTS' runs, tables, figures of PROFILE the reference
	$(PY) -m erci.analysis.reference --runs $(RESULTS)/raw/$(PROFILE) --tables $(RESULTS)/tables/$(PROFILE) \
		--figures $(RESULTS)/figures/$(PROFILE) --reference $(REFERENCE) --profile $(PROFILE)

## Add $(RESULTS)'s finished runs of PROFILE to the committed reference, beside the cells there
## (a long sweep's cells as they complete; unfinished ones are listed and left out).
add-reference: $(STAMP) ## add RESULTS' finished runs of PROFILE to the reference
	$(PY) -m erci.analysis.reference --add --runs $(RESULTS)/raw/$(PROFILE) --reference $(REFERENCE) --profile $(PROFILE)

## A verdict per claim (X-ERCI vs X, X-PERCI vs X-PER, ERCI vs its placebo) from RUNS (or
## VERDICT_RUNS) into $(RESULTS)/tables/PROFILE/verdict, never into the reference.
VERDICT_RUNS ?= $(RUNS)
verdict: $(STAMP) ## a verdict per claim from RUNS
	$(PY) -m erci.analysis.verdict --runs $(VERDICT_RUNS) --out $(RESULTS)/tables/$(PROFILE)/verdict

## Rebuild tables / figures from the runs on disk only (RUNS, default $(RESULTS)/raw/$(PROFILE)).
tables: $(STAMP) ## Tables 1-3 from RUNS (e.g. RUNS=results/reference/raw/quick)
	$(PY) -m erci.analysis.tables --runs $(RUNS) --out $(RESULTS)/tables/$(PROFILE) --seeds $(SEEDS)

plots: $(STAMP) ## figures from RUNS
	$(PY) -m erci.analysis.plots --runs $(RUNS) --tables $(RESULTS)/tables/$(PROFILE) --out $(RESULTS)/figures/$(PROFILE)

## Every benchmark of the README's table, one after another (time: docs/benchmarks.md; run nothing beside it).
bench: $(STAMP) ## every benchmark, with the bench extra (cpprb) installed (run nothing beside it)
	$(PIP) install -q -c requirements.lock -e ".[bench]" && for b in throughput replay causal memory collect highway_step; do $(PY) scripts/bench_$$b.py || exit $$?; done

clean-venv: ## delete .venv
	rm -rf .venv

## The overtaking study (paper RQ1, Figures 3-4): 300 highway-env instances -> causal module -> figures.
figure4: $(STAMP) ## the overtaking study (paper RQ1, Figures 3-4)
	$(PY) -m erci.explain.figure4 --n 300 --seed 0 --out $(RESULTS)/figures/overtaking

# The study's procedures (readings, same-CPU reruns, dose-response): their own file, after
# the variables it reads.
include mk/study.mk
