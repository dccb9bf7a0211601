# apf — make help lists the targets.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help install run test test-portable wheel-check bench bench-compare bench-loggers lint clean reproduce-thesis docs-beyond docs-escape robustness robustness-doc slurm-up slurm-down test-slurm

help:  ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN{FS=":.*## "}{printf "  %-18s %s\n",$$1,$$2}'

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	@touch $(STAMP)

install: $(STAMP)  ## create .venv and install apf (editable, with the dev extra)

run: $(STAMP)  ## run the default experiment (setup 1, level 1, kappa=15, 2500 episodes)
	$(BIN)/apf

# one worker per CPU, each test file on one worker (its module fixtures are built once; the
# docs test one page a group, longest first: tests/conftest.py);
# the slowest tests are listed at the end, to keep the suite cheap
TEST_ARGS ?= -n auto --dist loadgroup --durations=15
test: $(STAMP)  ## run the test suite (TEST_ARGS= for one process)
	$(BIN)/python -m pytest -q $(TEST_ARGS)

# the recorded digests again with other CPU kernels (docs/model.md §10): numpy's AVX2/FMA and
# AVX-512 loops off, glibc's FMA/AVX2 libm variants off; the same values as OTHER_KERNELS in
# tests/identity_panel.py (test_identity_panel.py checks they agree)
PORTABLE_NPY   := X86_V3 X86_V4
PORTABLE_GLIBC := glibc.cpu.hwcaps=-AVX2_Usable,-FMA_Usable,-AVX2,-FMA,-AVX512F
test-portable: $(STAMP)  ## the identity tests with numpy's and glibc's AVX2/FMA/AVX-512 code off: the same bits
	NPY_DISABLE_CPU_FEATURES="$(PORTABLE_NPY)" GLIBC_TUNABLES="$(PORTABLE_GLIBC)" \
	  $(BIN)/python -m pytest -q -n auto --dist loadgroup tests/test_identity_panel.py \
	  tests/test_portable_exp.py tests/test_trainer_perf_identity.py::test_same_numbers_as_before_the_speed_work \
	  -k "not other_cpu_kernels"

# build the wheel, install it into a fresh venv outside the repo, run each command there
wheel-check: $(STAMP)  ## the wheel as a user installs it: every file in it, apf, apf-report, apf-robustness run from it
	PY=$(BIN)/python .ci/wheel-check

# a one-node Slurm cluster on this machine (root, Debian/Ubuntu: installs slurm-wlm, munge,
# slurmdbd, mariadb-server); the tests marked slurm run against it (docs/integrations.md)
slurm-up:  ## start a one-node Slurm cluster here (as root; .ci/slurm-up)
	.ci/slurm-up

slurm-down:  ## stop the cluster slurm-up started (by its pids)
	.ci/slurm-down

test-slurm: $(STAMP)  ## the tests marked slurm, against the cluster of make slurm-up
	$(BIN)/python -m pytest -q -m slurm -p no:cacheprovider --durations=5

# every thesis preset (conf/experiment/), then apf-report on each, then
# outputs/thesis/REPORT.md; with hydra/launcher=batched (when it is installed) every sweep
# is fed by one training pool. THESIS_SET="episodes=300 seeds=2" adds overrides to every
# sweep (a quick look); THESIS_PARALLEL=N: N pool processes (auto: one per CPU; with the
# basic launcher, N sweeps at a time, auto: min(2, CPUs)). THESIS_RESUME=1: finish an
# interrupted reproduction (keep its finished jobs and maps, train the rest).
THESIS_SET      ?=
THESIS_PARALLEL ?= auto
THESIS_RESUME   ?=
reproduce-thesis: $(STAMP)  ## rerun the thesis' tables and claims: outputs/thesis/REPORT.md
	$(BIN)/python -m apfcli.report --reproduce outputs/thesis --parallel $(THESIS_PARALLEL) $(foreach s,$(THESIS_SET),--set $(s)) \
	  $(if $(filter 1 true yes,$(THESIS_RESUME)),--resume) \
	  --robustness-maps $(THESIS_ROBUST_MAPS) $(foreach s,$(THESIS_ROBUST_SET),--robustness-set $(s))

# the claims across each setup's map family, linked from REPORT.md: THESIS_ROBUST_MAPS maps
# per family at apf-robustness's default seeds (a smaller study than `make robustness`;
# docs/robustness.md), trained by reproduce-thesis in the sweeps' pool; thesis-robustness
# alone reruns (resumes) them.
# THESIS_ROBUST_SET="episodes=300" adds overrides to apf-robustness
THESIS_ROBUST_MAPS ?= 12
THESIS_ROBUST_SET  ?=
FAMILIES := setup1 setup2 setup3
thesis-robustness: $(STAMP)
	for f in $(FAMILIES); do $(BIN)/apf-robustness family=$$f maps=$(THESIS_ROBUST_MAPS) resume=true \
	  progress=false out=outputs/thesis/robustness/$$f $(THESIS_ROBUST_SET) || exit $$?; done
	$(BIN)/python -m apfcli.robustness.link --report outputs/thesis/REPORT.md $(foreach f,$(FAMILIES),outputs/thesis/robustness/$(f))

# every setup's family, ROBUST_MAPS maps each, apf-robustness's default seeds (8: every
# claim's test can reach alpha) x 2500 episodes, resumable; then robustness-doc.
# ROBUST_SET="workers=2 ..." adds overrides.
ROBUST_MAPS ?= 200
ROBUST_SET  ?=
robustness: $(STAMP)  ## the thesis' claims on 200 maps of each setup's family: docs/robustness.md
	for f in $(FAMILIES); do nice -n 10 $(BIN)/apf-robustness family=$$f maps=$(ROBUST_MAPS) \
	  resume=true progress=false out=outputs/robustness/$$f $(ROBUST_SET) || exit $$?; done
	$(MAKE) --no-print-directory robustness-doc

# the studies in outputs/robustness/ as they are (an unfinished one says how many maps it
# covers) into docs/robustness.md's generated block
robustness-doc: $(STAMP)  ## write the robustness studies' results into docs/robustness.md
	$(BIN)/python -m apfcli.robustness.link --doc docs/robustness.md $(foreach f,$(FAMILIES),outputs/robustness/$(f))

# the pool's workloads (reproduce-thesis scaled down, a robustness study, the Table 7.2
# sweep) beside the same commands on POOL_BASE, the commit before the pool
POOL_BASE ?= 31995e8
# the speed aims (the shortest run, a run's figures, the Table 7.2 sweep with figures) beside
# AIMS_BASE, the commit before they were worked on
AIMS_BASE ?= f1eaae7
bench: $(STAMP)  ## time the trainer (ns per agent-move, B = 1..1024, memory), the pool, the Table 7.2 sweep, the figures, the speed aims against AIMS_BASE, the pool's workloads against POOL_BASE and the Gymnasium env; writes docs/performance.md, docs/gymnasium.md
	$(BIN)/python benchmarks/bench.py --sweep --pool --figures --write-doc docs/performance.md $(BENCH_ARGS)
	$(BIN)/python benchmarks/bench.py --aims --against $(AIMS_BASE) --write-doc docs/performance.md $(BENCH_ARGS)
	$(BIN)/python benchmarks/pool_bench.py --against $(POOL_BASE) --write-doc docs/performance.md
	$(BIN)/python benchmarks/env_bench.py --write-doc docs/gymnasium.md

REV ?= HEAD~1
bench-compare: $(STAMP)  ## the trainer of this tree against commit REV, interleaved (REV=<commit>)
	$(BIN)/python benchmarks/bench.py --against $(REV) $(BENCH_ARGS)

bench-loggers: $(STAMP)  ## what each logger costs a default run, end to end; writes docs/tracking.md
	$(BIN)/python benchmarks/loggers.py --write-doc docs/tracking.md $(BENCH_ARGS)

docs-beyond: $(STAMP)  ## run the beyond preset (every level on every setup) and write its results into docs/beyond.md
	$(BIN)/apf -m +experiment=beyond hydra/launcher=batched hydra.sweep.dir=outputs/beyond progress=false
	$(BIN)/python -m tools.sweep_pages beyond outputs/beyond --write docs/beyond.md

# ESCAPE_ARGS: overrides of the preset's size, e.g. ESCAPE_ARGS='seeds=4 kappa=0,2,12' (the
# generated block names them)
docs-escape: $(STAMP)  ## run the escape preset (level 1 on setups 2, 3 with and without water) and write its results into docs/escape.md
	rm -rf outputs/escape
	$(BIN)/apf -m +experiment=escape hydra/launcher=batched hydra.sweep.dir=outputs/escape progress=false $(ESCAPE_ARGS)
	$(BIN)/python -m tools.sweep_pages escape outputs/escape --write docs/escape.md

LINTED := apfcli hydra_plugins tools benchmarks examples tests
lint: $(STAMP)  ## ruff (pyproject.toml: E F W I UP B, pydocstyle on the package) over the code, tools, benchmarks, examples and tests
	$(BIN)/ruff check $(LINTED)

clean:  ## remove the venv and caches (keeps outputs/)
	rm -rf $(VENV) .pytest_cache .hypothesis build dist *.egg-info
