# torchrl-pqda: `make train` and `make test` set up .venv on first use, then run.
# torch is installed first, on its own: a torch the user already has (system site-packages) is kept;
# otherwise TORCH_SPEC is installed (the CPU wheel 2.13.0 on our machines). Then the package, editable.

VENV ?= .venv
PYTHON ?= python3
TORCH_SPEC ?= torch==2.13.0
PY := $(VENV)/bin/python
# glibc returns every allocation above 32 MB to the OS and page-faults it back on the next update; keeping them
# made a CPU update 1.4x faster here (bench/update_speed.py). No effect on a GPU run's device memory.
export MALLOC_MMAP_THRESHOLD_ ?= 4000000000
STAMP := $(VENV)/.installed
ARGS ?=
# make eval-cvdmc: checkpoints or exported policies (a glob; several seeds), DMC-GB data root (video_easy/, video_hard/, color_*.pt;
# empty: the embedded defaults) or a folder per part, the distracting_cs backgrounds (DCS_DIR: DAVIS's
# JPEGImages/480p), episodes per look (DMC-GB: 100), looks (also distracting_cs, its 8 intensities), output
CKPT ?= runs/*/checkpoint.pt
DMCGB_ROOT ?=
VIDEO_EASY_DIR ?=
VIDEO_HARD_DIR ?=
COLOR_DIR ?=
DCS_DIR ?=
EPISODES ?= 100
LOOKS ?= train,dmcgb,cvdmc
# evaluations go per sweep (SWEEP below) and outside results/: evaluations of unrelated runs never mix
EVAL_OUT ?= runs/eval/$(SWEEP)
# make data: where DMC-GB's clips and colour sets go, and where from (any base URL with its layout; file:// too)
DATA_DIR ?= data/dmcgb
DATA_SOURCE ?= https://raw.githubusercontent.com/nicklashansen/dmcontrol-generalization-benchmark/main/src/env/data

# make sweep: SEEDS x ALGOS x TASKS as hydra multirun jobs into runs/$(SWEEP)/<preset>-<task>-s<seed>; with the
# joblib launcher JOBS run at once with THREADS torch threads each (JOBS x THREADS = the cores); LAUNCHER=slurm
# submits them to SLURM instead (configs/hydra/launcher/slurm.yaml). make aggregate: the sweep's tables and curves.
SEEDS ?= 0,1,2
ALGOS ?= sac,pqda
TASKS ?= cartpole-swingup
SWEEP ?= sweep
LAUNCHER ?= joblib
THREADS ?= 1
JOBS ?= $(shell $(PYTHON) -c "import os; print(max(1, (os.cpu_count() or 1) // $(THREADS)))")
AGG_OUT ?= results/sweeps/$(SWEEP)

.PHONY: setup train test bench lint clean data eval-cvdmc eval-robot sweep aggregate

setup: $(STAMP)

$(STAMP): pyproject.toml
	@if [ ! -x $(PY) ]; then \
	  if $(PYTHON) -c "import torch" 2>/dev/null; then \
	    echo "Using the torch already installed for $(PYTHON) (system site-packages)"; \
	    $(PYTHON) -m venv --system-site-packages $(VENV); \
	  else \
	    $(PYTHON) -m venv $(VENV); \
	  fi; \
	fi
	$(PY) -m pip install -q --upgrade pip
	@$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install -q "$(TORCH_SPEC)"
	$(PY) -m pip install -q -e ".[dev]"
	@touch $(STAMP)

train: $(STAMP)
	$(PY) recipes/pqda_sac.py $(ARGS)

# tests/ and the docstring Examples of torchrl_pqda/ (doctests; pyproject.toml's testpaths)
test: $(STAMP)
	$(PY) -m pytest -q $(ARGS)

bench: $(STAMP)
	$(PY) -m bench.update_speed
	$(PY) -m bench.augment_speed
	$(PY) -m bench.mask_quality

eval-cvdmc: $(STAMP)
	$(PY) recipes/eval_cvdmc.py --ckpt $(CKPT) --looks $(LOOKS) --episodes $(EPISODES) \
	  $(if $(DMCGB_ROOT),--dmcgb-root $(DMCGB_ROOT)) $(if $(VIDEO_EASY_DIR),--video-easy-dir $(VIDEO_EASY_DIR)) \
	  $(if $(VIDEO_HARD_DIR),--video-hard-dir $(VIDEO_HARD_DIR)) $(if $(COLOR_DIR),--color-dir $(COLOR_DIR)) \
	  $(if $(DCS_DIR),--distracting-cs-dir $(DCS_DIR)) --out $(EVAL_OUT) $(ARGS)

# DMC-GB's video_easy (10) and video_hard (100) clips and colour sets into DATA_DIR, verified (needs internet)
data: $(STAMP)
	$(PY) -m torchrl_pqda.data.dmcgb fetch --dest $(DATA_DIR) --source $(DATA_SOURCE)

# the robot tasks' train look and five test looks (the paper's Table 2)
eval-robot: $(STAMP)
	$(PY) recipes/eval_cvdmc.py --ckpt $(CKPT) --looks robot --episodes $(EPISODES) --out $(EVAL_OUT)/robot $(ARGS)

sweep: $(STAMP)
	$(PY) recipes/pqda_sac.py -m hydra/launcher=$(LAUNCHER) \
	  $(if $(filter joblib,$(LAUNCHER)),hydra.launcher.n_jobs=$(JOBS) threads=$(THREADS)) \
	  seed=$(SEEDS) algo=$(ALGOS) task=$(TASKS) 'run_dir=runs/$(SWEEP)/$${preset}-$${env.task}-s$${seed}' $(ARGS)

aggregate: $(STAMP)
	$(PY) recipes/aggregate.py runs/$(SWEEP) $(wildcard $(EVAL_OUT)/episodes.csv) --out $(AGG_OUT) $(AGG_ARGS)

lint: $(STAMP)
	$(PY) -m ruff check torchrl_pqda recipes bench tests

clean:
	rm -rf $(VENV) runs outputs .pytest_cache
