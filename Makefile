# graspxl_jax: every target calls the package; see README.md.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
HAND ?= mano
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: setup test test-slow test-all lint format bench bench-objects

setup: $(STAMP)

$(STAMP): pyproject.toml
	@command -v $(PY) >/dev/null || { echo "need $(PY) (or run: make PY=python3 ...)"; exit 1; }
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev,app]'
	touch $(STAMP)

# Headless GL (EGL, for mujoco.Renderer), ffmpeg (the MP4 videos) and chromium (the app's
# browser test, tests/test_app.py), from Debian packages when they are missing: the demo, the
# rollout tests and the notebooks need the first two.
.PHONY: sysdeps
sysdeps:
	@if command -v apt-get >/dev/null; then \
	  pkgs=""; \
	  ldconfig -p | grep -q libEGL_mesa || pkgs="libegl1 libegl-mesa0 libgl1-mesa-dri libgles2"; \
	  command -v ffmpeg >/dev/null || pkgs="$$pkgs ffmpeg"; \
	  command -v chromium >/dev/null || pkgs="$$pkgs chromium"; \
	  if [ -n "$$pkgs" ]; then echo "installing$$pkgs"; $(SUDO) apt-get update -qq && $(SUDO) apt-get install -y -qq $$pkgs >/dev/null; fi; \
	elif ! command -v ffmpeg >/dev/null; then echo "warning: no ffmpeg on PATH: videos (and the notebooks) will fail"; fi

test: setup sysdeps
	$(BIN)/python -m pytest -n 2 --dist loadgroup --durations=15 -m "not slow" --nbmake --nbmake-timeout=900 tests notebooks

# The slow end-to-end tests (PPO learning test, training determinism, SIGKILL + resume,
# train --plan, the tiny experiment, the backends' PD agreement; docs/training.md, "Tests").
test-slow: setup
	$(BIN)/python -m pytest -n 2 --dist loadgroup --durations=15 -m slow tests

# Everything, what CI runs (.ci/run): `make test`, then `make test-slow`; ~16 minutes on 2 cores.
test-all: test test-slow

lint: setup
	$(BIN)/ruff check graspxl_jax tests experiments
	$(BIN)/ruff format --check graspxl_jax tests experiments

format: setup
	$(BIN)/ruff format graspxl_jax tests experiments
	$(BIN)/ruff check --fix graspxl_jax tests experiments

# Every benchmark is `python -m graspxl_jax.bench <command>` (docs/benchmarks.md). `make bench`:
# the env step and the generator on this machine's default backend (native MuJoCo on a CPU).
bench: bench-env bench-generate

bench-objects: setup
	$(BIN)/python -m graspxl_jax.bench objects

.PHONY: train plot
RUN ?=

# The recipe of the shipped policies (graspxl_jax/train/recipes.py; docs/training.md, "Shipped
# policies") for HAND, sized for this machine (a CPU: native MuJoCo, 512 worlds, a progress row
# per PPO update; a GPU: MJX, 4096 worlds), in runs/$(HAND)-shipped, stopping between chunks
# after MINUTES; the same command resumes it.
SHIPPED_RUN ?= runs/$(HAND)-shipped
train: setup
	@if [ -f $(SHIPPED_RUN)/manifest.json ]; then \
	  $(BIN)/python -m graspxl_jax.train --resume $(SHIPPED_RUN) --max-minutes $(MINUTES); \
	else \
	  $(BIN)/python -m graspxl_jax.train --hand $(HAND) --recipe shipped --out $(SHIPPED_RUN) \
	    --max-minutes $(MINUTES); \
	fi

# A CPU-sized run (native backend, 512 worlds, 2 M-step chunks; docs/training.md, "Training on
# the CPU") that stops between chunks after MINUTES; the same command resumes it.
MINUTES ?= 120
CPU_RUN ?= runs/$(HAND)-cpu
CPU_SET := ppo.num_envs=512 curriculum.chunk_steps=2000000 curriculum.fixed_fraction=0.0 curriculum.eval_every=100
.PHONY: train-cpu
train-cpu: setup
	@if [ -f $(CPU_RUN)/manifest.json ]; then \
	  $(BIN)/python -m graspxl_jax.train --resume $(CPU_RUN) --backend native --max-minutes $(MINUTES); \
	else \
	  $(BIN)/python -m graspxl_jax.train --hand $(HAND) --backend native --objects objects/train.txt \
	    --steps 24000000 --set $(CPU_SET) --out $(CPU_RUN) --max-minutes $(MINUTES); \
	fi

# A grasp-plan run (one decision per episode; docs/training.md, "Grasp-plan policies") on the
# CPU, 20 480-episode chunks, stopping after MINUTES; the same command resumes it.
PLAN_RUN ?= runs/$(HAND)-plan
.PHONY: train-plan
train-plan: setup
	@if [ -f $(PLAN_RUN)/manifest.json ]; then \
	  $(BIN)/python -m graspxl_jax.train --resume $(PLAN_RUN) --backend native --max-minutes $(MINUTES); \
	else \
	  $(BIN)/python -m graspxl_jax.train --hand $(HAND) --plan --backend native --objects objects/train.txt \
	    --set curriculum.chunk_steps=20480 --out $(PLAN_RUN) --max-minutes $(MINUTES); \
	fi

# Our own hands' MJCF files (hands/mano, hands/faive) from their builders.
.PHONY: hands
hands: setup
	$(BIN)/python -m graspxl_jax.hands --write-files hands

plot: setup
	$(BIN)/python -m graspxl_jax.train.plot $(RUN)

.PHONY: bench-env
BATCH ?= 16

# On a GPU: make bench-env HAND=mano BATCH="1024 4096 8192"
bench-env: setup
	$(BIN)/python -m graspxl_jax.bench env --hand $(HAND) --objects 16 --batch $(BATCH) --profile --json

.PHONY: demo test-notebooks app
OUT ?= rollout_out
# Seed of the demo's sampled objective: 0, the default, with the shipped MANO policy (which
# lifts the mug 20 cm on it).
DEMO_SEED ?= 0

# The rollout on its defaults (shipped MANO policy, else the PD baseline; procedural:mug-0000;
# one sampled objective, seed $(DEMO_SEED)): motion, metrics, MP4 + GIF and the GraspXL layout in $(OUT)/.
demo: setup sysdeps
	$(BIN)/python -m graspxl_jax.rollout --seed $(DEMO_SEED) --out $(OUT)
	@echo "the video is $(OUT)/video.mp4 (and $(OUT)/video.gif)"

# The browser app on http://127.0.0.1:$(PORT)/<token>/ (open the URL it prints; docs/app.md):
# load a mesh, pick the objectives, run, watch and export. APP_ARGS: more flags (--object my.obj,
# --num 4, --policy DIR, --allow-dir DIR). Serving beyond this machine takes
# `--host 0.0.0.0 --expose`: anyone who reaches the port with the URL's token can then drive the
# app, which runs rollouts and writes files here.
PORT ?= 8080
APP_ARGS ?=
app: setup sysdeps
	$(BIN)/python -m graspxl_jax.app --hand $(HAND) --port $(PORT) $(APP_ARGS)

# The notebooks, executed on the CPU with their small sizes (GRASPXL_NOTEBOOK_SMALL=1, set by
# notebooks/conftest.py); `make test` runs them too.
test-notebooks: setup sysdeps
	$(BIN)/python -m pytest -n 2 --dist loadgroup --durations=5 --nbmake --nbmake-timeout=900 notebooks

.PHONY: bench-generate
GEN_BATCH ?= 1024
PREPARE ?= 16

# Full 180-step sequences/s (JSON on stdout) and Ray preprocessing objects/min on this machine.
# On one GPU: make bench-generate HAND=mano GEN_BATCH="4096 8192" PREPARE=0
bench-generate: setup
	$(BIN)/python -m graspxl_jax.bench generate --hand $(HAND) --batch $(GEN_BATCH) --prepare $(PREPARE)

.PHONY: experiment
NAME ?=
ARGS ?=

# One row of the paper's tables (experiments/configs/): train or resume its policy if needed,
# evaluate, write experiments/results/$(NAME).json. NAME=list lists them; NAME=table prints
# docs/results.md (make experiment NAME=table ARGS="--out docs/results.md").
experiment: setup
	@test -n "$(NAME)" || { echo "usage: make experiment NAME=<row>|list|table [ARGS=...]"; exit 2; }
	$(BIN)/python -m graspxl_jax.experiment $(NAME) $(ARGS)
