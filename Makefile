# One entry point per job. `make install` builds .venv from the project's own files.
PY      := .venv/bin/python
PIP     := .venv/bin/pip
STAMP   := .venv/.installed

.PHONY: install test test-slow lint demo bench clean-venv

$(STAMP): pyproject.toml requirements.lock
	python3.11 -m venv .venv || python3 -m venv .venv
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -c requirements.lock -e ".[dev]"
	touch $(STAMP)

install: $(STAMP)

## The tests (default suite; slow tests are behind the `slow` marker).
test: $(STAMP)
	$(PY) -m ruff check erci tests scripts
	$(PY) -m pytest -q

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

lint: $(STAMP)
	$(PY) -m ruff check erci tests scripts

## A short real training job: TD3 on Pendulum-v1 (about 2 minutes on 2 cores).
demo: $(STAMP)
	$(PY) -m erci.train algo=td3 env=pendulum profile=smoke profile.name=demo profile.episodes=60 env.learning_starts=1000

bench: $(STAMP)
	$(PY) scripts/bench_throughput.py
	$(PY) scripts/bench_replay.py

clean-venv:
	rm -rf .venv
