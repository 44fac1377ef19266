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
# The runs that `make tables plots verdict compare` read: your own by default; e.g.
# RUNS=results/reference/raw/quick rebuilds the committed quick runs' tables and figures into
# $(RESULTS)/tables/$(PROFILE) and $(RESULTS)/figures/$(PROFILE) (never into the reference;
# give the PROFILE of those runs, e.g. PROFILE=paper RUNS=results/reference/raw/paper).
RUNS ?= $(RESULTS)/raw/$(PROFILE)
# Extra overrides for the sweep, e.g. OVERRIDES="env=reacher" for one environment's cells.
OVERRIDES ?=
# PDFs carry no build date (matplotlib honours SOURCE_DATE_EPOCH): rebuilt figures are byte-equal.
export SOURCE_DATE_EPOCH ?= 0

.PHONY: help install test test-slow test-slurm lint demo bench reproduce-table1 paper-protocol paper-tables paper-reference compare cross-cpu readings-part1 readings-part2 readings-part3 readings-tables readings-reference readings-same-cpu update-reference add-reference verdict tables plots figure4 clean-venv

$(STAMP): pyproject.toml requirements.lock
	python3.11 -m venv .venv || python3 -m venv .venv
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -c requirements.lock -e ".[dev]"
	touch $(STAMP)

## This list (each target's `## ...` note on its rule line).
help: ## this list
	@awk -F':.*## ' '/^[a-z][a-z0-9-]*:.*## / {printf "  make %-18s %s\n", $$1, $$2}' $(firstword $(MAKEFILE_LIST))

install: $(STAMP) ## build .venv from pyproject.toml + requirements.lock

## The tests (default suite; slow tests are behind the `slow` marker).
# pytest-xdist workers for the default suite: one per core by default (TEST_JOBS=0: one process);
# a test file stays on one worker, so its module fixtures are built once.
TEST_JOBS ?= auto
test: $(STAMP) ## ruff + the default test suite (over every core: TEST_JOBS=auto)
	$(PY) -m ruff check erci tests scripts hydra_plugins
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadfile

test-slow: $(STAMP) ## the tests behind the slow marker
	$(PY) -m pytest -q -m slow

## The `slurm` tests on a throwaway single-node SLURM cluster (munge, mariadb + slurmdbd,
## slurmctld, slurmd on 127.0.0.1, state in a temporary directory; stopped afterwards).
## Installs the Debian packages when missing (needs root and apt). About 5-10 minutes.
test-slurm: $(STAMP) ## the slurm tests on a throwaway local SLURM cluster (root, apt)
	bash scripts/slurm/cluster.sh test

lint: $(STAMP) ## ruff only
	$(PY) -m ruff check erci tests scripts hydra_plugins

## The smallest real ERCI job, then its explanation: TD3 with ERCI replay on Pendulum-v1,
## 60 episodes (conf/profile/demo.yaml), 4 causal refreshes of 15 episodes each (real
## analyses, none falls back), then `python -m erci.explain` on the run. Measured: 106 s
## for the whole target (95 s of training), beside a 2-job training sweep on 2 cores (load
## average 3.7-4.2); less on a quiet machine. A finished demo is not trained again.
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

## The paper's Table 1 grid at PROFILE (quick: ~1 h on 2 cores; paper: a cluster's job),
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

## The committed paper-protocol cells' tables, figures and verdict: over PAPER_TABLE_ENVS
## together (the environments whose 50 cells are all committed; an environment whose sweep
## is still running stays out) and each of them alone in <env>/, into $(RESULTS)/tables/paper
## and $(RESULTS)/figures/paper (both replaced). `make paper-reference` makes them the committed ones.
PAPER_RUNS ?= $(REFERENCE)/raw/paper
PAPER_TABLE_ENVS ?= reacher,highway,humanoid,intersection
paper-tables: $(STAMP) ## rebuild the committed paper tables, figures and verdicts into RESULTS
	rm -rf $(RESULTS)/tables/paper $(RESULTS)/figures/paper
	$(PY) -m erci.analysis.verdict --runs $(PAPER_RUNS) --envs $(PAPER_TABLE_ENVS) --out $(RESULTS)/tables/paper/verdict
	$(PY) -m erci.analysis.tables --runs $(PAPER_RUNS) --envs $(PAPER_TABLE_ENVS) --out $(RESULTS)/tables/paper --seeds $(SEEDS_paper) \
		--verdict $(RESULTS)/tables/paper/verdict/verdict.csv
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
## The committed paper cells rerun on another CPU type (results/reference/cross_cpu, issue 27)
## set in place of their committed originals, per environment: which cells differ and how far
## Tables 2-3 move against the reference's seed spread; into $(RESULTS)/tables/cross_cpu.
CROSS_CPU := $(REFERENCE)/cross_cpu/raw/paper
cross-cpu: $(STAMP) ## the reference with its cells rerun on another CPU in place, compared
	rm -rf $(RESULTS)/tables/cross_cpu $(RESULTS)/cross_cpu_overlay && mkdir -p $(RESULTS)/tables/cross_cpu
	for env in $$(ls $(CROSS_CPU)); do \
		mkdir -p $(RESULTS)/cross_cpu_overlay/raw/paper && cp -r $(REFERENCE)/raw/paper/$$env $(RESULTS)/cross_cpu_overlay/raw/paper/; \
		for cell in $$(cd $(CROSS_CPU) && ls -d $$env/*/seed_*); do \
			rm -rf $(RESULTS)/cross_cpu_overlay/raw/paper/$$cell && cp -r $(CROSS_CPU)/$$cell $(RESULTS)/cross_cpu_overlay/raw/paper/$$cell; \
		done; \
		$(PY) -m erci.analysis.compare --runs $(RESULTS)/cross_cpu_overlay/raw/paper/$$env \
			--reference $(REFERENCE)/raw/paper/$$env > $(RESULTS)/tables/cross_cpu/$$env.txt || exit $$?; \
		echo "$(RESULTS)/tables/cross_cpu/$$env.txt"; \
	done
	rm -rf $(RESULTS)/cross_cpu_overlay

compare: $(STAMP) ## how RESULTS' runs compare with the committed reference
	@if [ ! -d $(REFERENCE)/raw/$(PROFILE) ]; then \
		echo "compare: no committed reference for PROFILE=$(PROFILE) ($(REFERENCE)/raw/$(PROFILE)); nothing to compare with"; \
	else \
		$(PY) -m erci.analysis.compare --runs $(RUNS) --reference $(REFERENCE)/raw/$(PROFILE); \
	fi

## Make $(RESULTS)'s runs, tables and figures of PROFILE the committed reference (then review and commit).
update-reference: $(STAMP) ## make RESULTS' runs, tables, figures of PROFILE the reference
	$(PY) -m erci.analysis.reference --runs $(RESULTS)/raw/$(PROFILE) --tables $(RESULTS)/tables/$(PROFILE) \
		--figures $(RESULTS)/figures/$(PROFILE) --reference $(REFERENCE) --profile $(PROFILE)

## Add $(RESULTS)'s finished runs of PROFILE to the committed reference, beside the cells there
## (a long sweep's cells as they complete; unfinished ones are listed and left out).
add-reference: $(STAMP) ## add RESULTS' finished runs of PROFILE to the reference
	$(PY) -m erci.analysis.reference --add --runs $(RESULTS)/raw/$(PROFILE) --reference $(REFERENCE) --profile $(PROFILE)

## A verdict per claim (X-ERCI vs X, X-PERCI vs X-PER, ERCI vs its placebo) from PROFILE's runs
## into $(RESULTS)/tables/PROFILE/verdict; RUNS=results/reference/raw/paper PROFILE=paper (or
## VERDICT_RUNS=...) reads the committed paper cells instead (the output still goes to your
## results, never the reference).
VERDICT_RUNS ?= $(RUNS)
verdict: $(STAMP) ## a verdict per claim from RUNS
	$(PY) -m erci.analysis.verdict --runs $(VERDICT_RUNS) --out $(RESULTS)/tables/$(PROFILE)/verdict

## The readings study, part 1 (issue 26, docs/causal.md "Readings"): each reading switch alone
## on TD3-ERCI Reacher at the paper's protocol, seed-major, one cell at a time, each reading
## into $(RESULTS)/readings/<name>/raw; resumable, finished cells skipped; SEEDS_READINGS runs
## part of it. Commit a reading's finished cells with python -m erci.analysis.reference --add
## --runs $(RESULTS)/readings/<name>/raw/paper --reference results/reference/readings/<name> --profile paper.
SEEDS_READINGS ?= 0 1 2 3 4
# one paper-protocol cell at a time, one torch thread, log lines instead of a progress bar
PAPER_CELL = $(PY) -m erci.train profile=paper torch_threads=1 logging.progress_bar=false
READINGS_PART1 := weight_scope_refresh:buffer.weight_scope=refresh analyse_warmup_false:buffer.analyse_warmup=false \
	min_presence_0.1:causal.min_presence=0.1 signed_strength_true:buffer.signed_strength=true \
	stratified_false:buffer.stratified=false perci_dilute:buffer=perci,buffer.perci_mix=dilute
readings-part1: $(STAMP) ## the readings study part 1 (6 switches x 5 seeds, TD3 Reacher, paper protocol)
	for s in $(SEEDS_READINGS); do for r in $(READINGS_PART1); do \
		name=$${r%%:*}; over=$$(echo $${r#*:} | tr , ' '); \
		case "$$over" in buffer=perci*) ;; *) over="buffer=erci $$over";; esac; \
		$(PAPER_CELL) env=reacher algo=td3 $$over seed=$$s results_dir=$(RESULTS)/readings/$$name/raw || exit $$?; \
	done; done

## Part 2: the presets of the reading closest to the paper's text (buffer=erci_text,
## buffer=perci_text), DDPG and TD3, on Reacher, Highway (highway-fast-v0, as the committed
## Highway cells) and Humanoid, seed-major; each preset's runs into $(RESULTS)/readings/<preset>/raw
## (their run directories are <algo>-erci / <algo>-perci, as ERCI's and PERCI's).
READINGS_PART2_ENVS ?= reacher highway humanoid
readings-part2: $(STAMP) ## the readings study part 2 (2 presets x 2 algos x 3 envs x 5 seeds, paper protocol)
	for s in $(SEEDS_READINGS); do for env in $(READINGS_PART2_ENVS); do for algo in ddpg td3; do \
		for preset in erci_text perci_text; do \
		fast=$$([ $$env = highway ] && echo env.fast=true); \
		$(PAPER_CELL) env=$$env algo=$$algo buffer=$$preset $$fast seed=$$s results_dir=$(RESULTS)/readings/$$preset/raw || exit $$?; \
	done; done; done; done

## Part 3: i.i.d. vs stratified draws on Highway TD3 (highway-fast-v0) with 10 seeds: the flat
## control with buffer.stratified=false for seeds 0-9 into $(RESULTS)/readings/flat_stratified_false/raw,
## and TD3 and the flat control for seeds 5-9 (the committed ones hold 0-4) into
## $(RESULTS)/extra_seeds/raw; seed-major, resumable. Analyse with python -m erci.analysis.readings
## --baselines results/reference/controls/raw/paper results/reference/extra_seeds/raw/paper.
SEEDS_PART3 ?= 0 1 2 3 4 5 6 7 8 9
readings-part3: $(STAMP) ## the readings study part 3 (20 cells, TD3 Highway, paper protocol)
	for s in $(SEEDS_PART3); do \
		if [ $$s -ge 5 ]; then for b in uniform erci_flat; do \
			$(PAPER_CELL) env=highway env.fast=true algo=td3 buffer=$$b seed=$$s results_dir=$(RESULTS)/extra_seeds/raw || exit $$?; \
		done; fi; \
		$(PAPER_CELL) env=highway env.fast=true algo=td3 buffer=erci_flat buffer.stratified=false seed=$$s \
			results_dir=$(RESULTS)/readings/flat_stratified_false/raw || exit $$?; \
	done

## The verdict per reading from the committed readings (results/reference/readings), against the
## committed paper runs joined by the controls and any extra seeds, into $(RESULTS)/tables/readings;
## readings-reference makes them the committed ones (results/reference/tables/readings).
READINGS_BASELINES := $(wildcard $(REFERENCE)/controls/raw/paper $(REFERENCE)/extra_seeds/raw/paper)
## With part 3's cells it also writes the control window (python -m erci.analysis.pre_refresh)
## of Highway TD3's flat control against TD3 over seeds 0-9, with ERCI's stratified draws
## (window_flat_stratified.txt) and with i.i.d. draws (window_flat_iid.txt).
PART3_TD3 := $(PAPER_RUNS)/highway/td3-uniform $(wildcard $(REFERENCE)/extra_seeds/raw/paper/highway/td3-uniform)
PART3_FLAT := $(REFERENCE)/controls/raw/paper/highway/td3-erci_flat \
	$(wildcard $(REFERENCE)/extra_seeds/raw/paper/highway/td3-erci_flat)
PART3_IID := $(wildcard $(REFERENCE)/readings/flat_stratified_false/raw/paper/highway)
readings-tables: $(STAMP) ## the verdict per reading of the committed readings cells
	rm -rf $(RESULTS)/tables/readings
	$(PY) -m erci.analysis.readings --paper $(PAPER_RUNS) --readings $(REFERENCE)/readings \
		$(if $(READINGS_BASELINES),--baselines $(READINGS_BASELINES)) --out $(RESULTS)/tables/readings
	$(if $(PART3_IID),$(PY) -m erci.analysis.pre_refresh --per-seed $(PART3_TD3) $(PART3_FLAT) \
		> $(RESULTS)/tables/readings/window_flat_stratified.txt)
	$(if $(PART3_IID),$(PY) -m erci.analysis.pre_refresh --per-seed $(PART3_TD3) $(PART3_IID) \
		> $(RESULTS)/tables/readings/window_flat_iid.txt)

readings-reference: readings-tables readings-same-cpu ## make those (and readings-same-cpu's) the committed ones
	rm -rf $(REFERENCE)/tables/readings $(REFERENCE)/tables/readings_same_cpu && mkdir -p $(REFERENCE)/tables
	cp -r $(RESULTS)/tables/readings $(REFERENCE)/tables/readings
	cp -r $(RESULTS)/tables/readings_same_cpu $(REFERENCE)/tables/readings_same_cpu

## The same verdicts on one CPU type where the reruns allow it: every baseline arm that
## results/reference/cross_cpu reruns whole (each seed the reference holds) replaces its
## committed arm, so that arm's comparisons do not mix CPU types; arms rerun in part stay
## as committed. Into $(RESULTS)/tables/readings_same_cpu; the swapped arms are printed.
readings-same-cpu: $(STAMP) ## the readings' verdicts against baseline arms rerun on their CPU type
	rm -rf $(RESULTS)/tables/readings_same_cpu $(RESULTS)/readings_overlay && mkdir -p $(RESULTS)/readings_overlay/raw
	cp -r $(PAPER_RUNS) $(RESULTS)/readings_overlay/raw/paper
	for arm in $$(cd $(CROSS_CPU) && ls -d */*); do \
		if [ "$$(ls $(CROSS_CPU)/$$arm)" = "$$(ls $(PAPER_RUNS)/$$arm 2>/dev/null)" ]; then \
			rm -rf $(RESULTS)/readings_overlay/raw/paper/$$arm && cp -r $(CROSS_CPU)/$$arm $(RESULTS)/readings_overlay/raw/paper/$$arm; \
			echo "readings-same-cpu: $$arm from $(CROSS_CPU)"; \
		fi; \
	done
	$(PY) -m erci.analysis.readings --paper $(RESULTS)/readings_overlay/raw/paper --readings $(REFERENCE)/readings \
		$(if $(READINGS_BASELINES),--baselines $(READINGS_BASELINES)) --out $(RESULTS)/tables/readings_same_cpu
	rm -rf $(RESULTS)/readings_overlay

## Rebuild tables / figures from the runs on disk only (RUNS, default $(RESULTS)/raw/$(PROFILE)).
tables: $(STAMP) ## Tables 1-3 from RUNS (e.g. RUNS=results/reference/raw/quick)
	$(PY) -m erci.analysis.tables --runs $(RUNS) --out $(RESULTS)/tables/$(PROFILE) --seeds $(SEEDS)

plots: $(STAMP) ## figures from RUNS
	$(PY) -m erci.analysis.plots --runs $(RUNS) --tables $(RESULTS)/tables/$(PROFILE) --out $(RESULTS)/figures/$(PROFILE)

## Every benchmark of the README's table, one after another (~30 min on 2 cores; run nothing beside it).
bench: $(STAMP) ## every benchmark (~30 min; run nothing beside it)
	$(PY) scripts/bench_throughput.py
	$(PY) scripts/bench_replay.py
	$(PY) scripts/bench_causal.py
	$(PY) scripts/bench_memory.py
	$(PY) scripts/bench_collect.py
	$(PY) scripts/bench_highway_step.py

clean-venv: ## delete .venv
	rm -rf .venv

## The overtaking study (paper RQ1, Figures 3-4): 300 highway-env instances -> causal module -> figures.
figure4: $(STAMP) ## the overtaking study (paper RQ1, Figures 3-4)
	$(PY) -m erci.explain.figure4 --n 300 --seed 0 --out $(RESULTS)/figures/overtaking
