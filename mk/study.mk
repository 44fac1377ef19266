# The study's procedures (issues 26, 27, 40): the readings of the paper's open steps, the
# same-CPU reruns, the dose-response study. Included by the Makefile (same variables); the
# product's targets are in the Makefile itself.
.PHONY: cross-cpu readings-part1 readings-part2 readings-part3 readings-tables readings-reference \
	readings-same-cpu dose-tables dose-reference seeds-verdict seeds-reference \
	pilot-tables pilot-reference study-add study-reference

# The pages whose generated blocks (erci.analysis.snippets) quote the study's committed tables
SNIPPET_DOCS := README.md docs/results-paper.md docs/results-dose.md docs/results-readings.md
# each *-reference target rewrites them; study-reference runs several and rewrites them once
WRITE_SNIPPETS ?= $(PY) -m erci.analysis.snippets --write $(SNIPPET_DOCS)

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
	$(if $(PART3_IID),$(PY) -m erci.analysis.pre_refresh --per-seed --reading flat_stratified_false $(PART3_TD3) $(PART3_IID) \
		> $(RESULTS)/tables/readings/window_flat_iid.txt)

readings-reference: readings-tables readings-same-cpu ## make those (and readings-same-cpu's) the committed ones
	rm -rf $(REFERENCE)/tables/readings $(REFERENCE)/tables/readings_same_cpu && mkdir -p $(REFERENCE)/tables
	cp -r $(RESULTS)/tables/readings $(REFERENCE)/tables/readings
	cp -r $(RESULTS)/tables/readings_same_cpu $(REFERENCE)/tables/readings_same_cpu
	$(WRITE_SNIPPETS)

## The same verdicts on one CPU type where the reruns allow it: every baseline arm whose
## seeds results/reference/cross_cpu, or else the registered seeds' group
## (results/reference/seeds), reruns all of is replaced by those reruns (the same seeds), so
## that arm's comparisons do not mix CPU types; arms rerun in part stay as committed. Into
## $(RESULTS)/tables/readings_same_cpu; the swapped arms are printed. The rule is
## erci.analysis.same_cpu's, which the literal-reading table uses too.
readings-same-cpu: $(STAMP) ## the readings' verdicts against baseline arms rerun on their CPU type
	rm -rf $(RESULTS)/tables/readings_same_cpu $(RESULTS)/readings_overlay && mkdir -p $(RESULTS)/readings_overlay/raw
	$(PY) -m erci.analysis.same_cpu --reference $(REFERENCE) --paper $(PAPER_RUNS) --out $(RESULTS)/readings_overlay/raw/paper
	$(PY) -m erci.analysis.readings --paper $(RESULTS)/readings_overlay/raw/paper --readings $(REFERENCE)/readings \
		$(if $(READINGS_BASELINES),--baselines $(READINGS_BASELINES)) --out $(RESULTS)/tables/readings_same_cpu
	rm -rf $(RESULTS)/readings_overlay

## The dose-response study (issue 40, docs/results-dose.md): its tables and figure from the
## committed cells (results/reference/dose, the same-CPU baselines), into $(RESULTS)/tables/dose;
## dose-reference makes them the committed ones. The cells: scripts/dose_study.py (two streams).
dose-tables: $(STAMP) ## the dose-response study's tables and figure from the committed cells
	rm -rf $(RESULTS)/tables/dose
	$(PY) -m erci.analysis.dose --reference $(REFERENCE) --out $(RESULTS)/tables/dose

dose-reference: dose-tables ## make those the committed ones
	rm -rf $(REFERENCE)/tables/dose $(REFERENCE)/figures/dose && mkdir -p $(REFERENCE)/figures/dose
	cp -r $(RESULTS)/tables/dose $(REFERENCE)/tables/dose
	mv $(REFERENCE)/tables/dose/dose_response.png $(REFERENCE)/figures/dose/dose_response.png
	$(WRITE_SNIPPETS)

## Seeds where they decide (issue 41, docs/results-paper.md): the registered rows (erci/analysis/seeds.py's
## REGISTERED: Highway TD3-ERCI vs TD3 at 10 per arm, Humanoid TD3-PERCI vs TD3-PER at 20), both arms
## on AMD EPYC, from results/reference/seeds and extra_seeds; every committed seed counts, and each row
## says whether its count is reached. Into $(RESULTS)/tables/seeds; seeds-reference commits them.
seeds-verdict: $(STAMP) ## the registered seed counts' rows over every committed AMD seed
	$(PY) -m erci.analysis.seeds --reference $(REFERENCE) --out $(RESULTS)/tables/seeds

seeds-reference: seeds-verdict ## make those the committed ones (results/reference/tables/seeds)
	rm -rf $(REFERENCE)/tables/seeds && cp -r $(RESULTS)/tables/seeds $(REFERENCE)/tables/seeds
	$(WRITE_SNIPPETS)

## The Racetrack pilot (issue 41, docs/protocol.md): DDPG vs DDPG-ERCI at the paper protocol with episodes
## capped at 300 steps, its own cells (results/reference/racetrack_pilot; scripts/dose_study.py --stream
## racetrack): its verdict, Tables 2-3 entries, cap share and cost per cell into $(RESULTS)/tables/racetrack_pilot;
## pilot-reference commits them (make paper-tables then gives Tables 2-3 their pilot rows).
PILOT_RUNS := $(REFERENCE)/racetrack_pilot/raw/paper
# PILOT_TABLES is read by the Makefile's paper-tables too
PILOT_TABLES := $(REFERENCE)/tables/racetrack_pilot
pilot-tables: $(STAMP) ## the Racetrack pilot's verdict, cap share and cost per cell
	$(PY) -m erci.analysis.pilot --runs $(PILOT_RUNS) --out $(RESULTS)/tables/racetrack_pilot

pilot-reference: pilot-tables ## make those the committed ones (results/reference/tables/racetrack_pilot)
	rm -rf $(REFERENCE)/tables/racetrack_pilot && cp -r $(RESULTS)/tables/racetrack_pilot $(REFERENCE)/tables/racetrack_pilot
	$(WRITE_SNIPPETS)

## Commit the study streams' finished cells as they complete: every group scripts/dose_study.py
## writes under its --results (STUDY_RUNS; the script's --groups names them) is added to its reference folder (unfinished cells are
## listed and left out), then the study's committed tables, figures and generated prose are
## rebuilt (study-reference). Run the tests before committing them.
study-add: $(STAMP) ## add the finished cells under STUDY_RUNS (dose_study.py's --results) to the reference
	@test -n "$(STUDY_RUNS)" -a -d "$(STUDY_RUNS)" || \
		{ echo "study-add: STUDY_RUNS=<scripts/dose_study.py's --results directory> is required" >&2; exit 2; }
	for g in $$($(PY) scripts/dose_study.py --groups); do if [ -d $(STUDY_RUNS)/$$g/raw/paper ]; then \
		$(PY) -m erci.analysis.reference --add --runs $(STUDY_RUNS)/$$g/raw/paper --reference $(REFERENCE)/$$g \
			--profile paper || exit $$?; fi; done

study-reference: study-add ## study-add, then every study table, figure and page that reads the cells
	$(MAKE) --no-print-directory dose-reference seeds-reference readings-reference WRITE_SNIPPETS=:
	if [ -d $(PILOT_RUNS) ]; then $(MAKE) --no-print-directory pilot-reference WRITE_SNIPPETS=:; fi
	$(WRITE_SNIPPETS)
