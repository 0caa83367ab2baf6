# The two commands of the README's quick start: `make run` and `make test`.
# Both create .venv when it is missing and install what they need into it.

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# ROS 2's wheels get a virtualenv of their own: beside ROS 1's Debian packages they would shadow
# them (both ship std_msgs, sensor_msgs, ...). The ROS 2 tests run their nodes in it.
VENV_ROS2 ?= .venv-ros2
export VSN_ROS2_PYTHON := $(CURDIR)/$(VENV_ROS2)/bin/python
# torch and torchvision first, pinned: this pair imports together (see README, Install).
TORCH := torch==2.14.1 torchvision==0.29.1
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl
export MESA_SHADER_CACHE_DIR ?= $(CURDIR)/.cache/mesa
export YOLO_OFFLINE := 1
export YOLO_AUTOINSTALL := 0
export HF_HUB_OFFLINE := 1
export TRANSFORMERS_OFFLINE := 1
RUN_OUT ?= out/bench

.PHONY: run test lint bench clean system-deps docs-check mutants student

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# The core install: everything `make run` needs (no torch, no model weights).
$(VENV)/.core: pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e .
	touch $@

# Everything the tests need: torch, transformers, ultralytics, ray, pytest, hypothesis, ruff.
$(VENV)/.all: pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet $(TORCH)
	$(BIN)/pip install --quiet -e '.[all,ray,test]'
	touch $(VENV)/.core $@

# The package and `.[ros2]` (rclpy, Fast DDS, the message packages): no torch.
$(VENV_ROS2)/.ros2: pyproject.toml
	$(PYTHON) -m venv $(VENV_ROS2)
	$(VENV_ROS2)/bin/pip install --quiet --upgrade pip
	$(VENV_ROS2)/bin/pip install --quiet -e '.[ros2]'
	touch $@

# Debian packages the tests use: Mesa for offscreen rendering (EGL, OSMesa fallback).
system-deps:
	@bash .ci/system-deps

# The main job: the paper's Table I benchmark on the embedded defaults (4 scenarios x DWA, BC,
# VLM-Social-Nav x 21 seeds, the oracle advisor); prints table.md, writes everything to RUN_OUT.
run: $(VENV)/.core
	@mkdir -p $(MESA_SHADER_CACHE_DIR)
	$(BIN)/vsn bench --out $(RUN_OUT)

test: system-deps $(VENV)/.all $(VENV_ROS2)/.ros2
	@mkdir -p $(MESA_SHADER_CACHE_DIR)
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/python -m pytest -q

# The command examples of README.md and docs/*.md still run (tests/test_docs.py says which run
# as written, which with a reduced workload, which as --help): a few minutes. `make test` runs
# the same file, with the examples that run episodes reduced to --help.
docs-check: $(VENV)/.all
	@mkdir -p $(MESA_SHADER_CACHE_DIR)
	DOCS_CHECK_FULL=1 $(BIN)/python -m pytest -q tests/test_docs.py

# Mutation testing of the core modules (tests/mutants.toml), each in a scratch copy under
# out/mutants/work/: the kill rate per module, printed and in out/mutants/report.md. Not part of
# `make test` (it takes minutes). One module: make mutants MODULE=social/answer.py
mutants: $(VENV)/.all
	$(BIN)/python tests/mutants.py $(foreach m,$(MODULE),--module $(m))

lint: $(VENV)/.all
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/ruff format --check src tests benchmarks examples

# The speed benchmarks (each prints one JSON object).
bench: $(VENV)/.core
	@mkdir -p $(MESA_SHADER_CACHE_DIR)
	$(BIN)/python benchmarks/planner.py
	$(BIN)/python benchmarks/clouds.py
	$(BIN)/python benchmarks/advisor.py
	$(BIN)/python benchmarks/sim.py
	$(BIN)/python benchmarks/eval_bench.py

# The packaged student advisor (issue 12, docs/distill.md): the oracle's answers at every
# query moment of 1,120 generated scenes (sim.random_scenes, the training set), then of every
# packaged scenario at seeds 100..103 (never the bench's 0..20; validation only, so every
# packaged scenario is an unseen one), each as two collects in parallel (one per core), then
# the student trained. Deterministic; 22-35 min on 2 cores (docs/distill.md).
STUDENT_DATA ?= out/student
student: $(VENV)/.all
	@mkdir -p $(MESA_SHADER_CACHE_DIR)
	rm -rf $(STUDENT_DATA)
	$(BIN)/vsn distill collect --out $(STUDENT_DATA)/r1 --random-scenes 0..279 --seeds 0 & a=$$!; \
	  $(BIN)/vsn distill collect --out $(STUDENT_DATA)/r2 --random-scenes 280..559 --seeds 0 & b=$$!; \
	  wait $$a && wait $$b
	$(BIN)/vsn distill collect --out $(STUDENT_DATA)/r3 --random-scenes 560..839 --seeds 0 & a=$$!; \
	  $(BIN)/vsn distill collect --out $(STUDENT_DATA)/r4 --random-scenes 840..1119 --seeds 0 & b=$$!; \
	  wait $$a && wait $$b
	$(BIN)/vsn distill collect --out $(STUDENT_DATA)/p1 --seeds 100..101 & a=$$!; \
	  $(BIN)/vsn distill collect --out $(STUDENT_DATA)/p2 --seeds 102..103 & b=$$!; \
	  wait $$a && wait $$b
	$(BIN)/vsn distill train $(STUDENT_DATA)/r1 $(STUDENT_DATA)/r2 $(STUDENT_DATA)/r3 \
	  $(STUDENT_DATA)/r4 --seed 0 --force \
	  --val-dir $(STUDENT_DATA)/p1 --val-dir $(STUDENT_DATA)/p2 \
	  --out src/vlm_social_nav/distill/default_student.npz > $(STUDENT_DATA)/train.log
	@grep -v -e '^{' -e '^epoch' $(STUDENT_DATA)/train.log | head -n 5

clean:
	rm -rf $(VENV) $(VENV_ROS2) out .cache .pytest_cache
