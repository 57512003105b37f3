# gesturedata — `make report` (the main job) and `make test` work on a fresh machine with only
# Python >= 3.11 and make: they create or update .venv themselves.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install install-gan test test-slow test-all lint format typecheck check bench demo-data report clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@# the GAN generator: torch's CPU build (kept on disk on the project's machines); a failure
	@# here only makes the `gan` generator unavailable, the rest works without it
	-$(BIN)/python -m pip install --quiet -e '.[gan]'
	@# the Ray executor (`--executor ray`); its tests skip with a reason without it
	-$(BIN)/python -m pip install --quiet -e '.[ray]'
	@touch $(STAMP)

install: $(STAMP)

# the quick suite (a few minutes); `make test-slow` runs the slow end-to-end, Ray and fuzz tests
# (the fuzzer at its fixed seed, about 250 s), which CI (.ci/run) runs as well; `make test-all`
# runs the quick suite, the slow tests and the fuzzer seeded with today's date (UTC), printing
# the seed: GESTUREDATA_FUZZ_SEED=<that seed> $(BIN)/pytest -m fuzz tests/fuzz replays it
test: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow and not fuzz"

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m "slow or fuzz"

test-all: test
	$(BIN)/python -m pytest -q -m "slow and not fuzz"
	@seed=$$(date -u +%Y%m%d); \
	echo "test-all: fuzz seed $$seed (replay: GESTUREDATA_FUZZ_SEED=$$seed $(BIN)/pytest -m fuzz tests/fuzz)"; \
	GESTUREDATA_FUZZ_SEED=$$seed $(BIN)/python -m pytest -q -m fuzz tests/fuzz

lint: $(STAMP)
	$(BIN)/ruff check gesturedata tests benchmarks
	$(BIN)/ruff format --check gesturedata tests benchmarks

format: $(STAMP)
	$(BIN)/ruff format gesturedata tests benchmarks
	$(BIN)/ruff check --fix gesturedata tests benchmarks

typecheck: $(STAMP)
	$(BIN)/mypy

check: lint typecheck test

bench: $(STAMP)
	$(BIN)/python -m benchmarks

demo-data: $(STAMP)
	$(BIN)/gesturedata demo -o recordings/ --if-missing

report: demo-data
	$(BIN)/gesturedata report --config reports/report.toml -o reports/

clean:
	rm -rf reports/report.* reports/figures reports/tables reports/audit datasets
