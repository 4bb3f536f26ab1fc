# The README's two commands are `make demo` and `make test`; each sets up what it needs.
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.setup-stamp
PACKAGES := ros_ws/src/icub_sim_bridge ros_ws/src/som_codec ros_ws/src/mtrnn_lang
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: setup audio-tools speech-model listener test lint demo bench record train levers docs other-sets paper colcon clean

setup: $(STAMP) audio-tools speech-model

# The speech recogniser's default acoustic model, adapted to the commands in espeak-ng's voices (about a
# minute, once: it is cached in ~/.cache/mtrnn_lang). It needs espeak-ng; without it, use the bundled model.
speech-model: $(STAMP) audio-tools
	@if command -v espeak-ng >/dev/null; then $(BIN)/mtrnn-lang adapt-speech >/dev/null; \
	  else echo 'warning: no espeak-ng, so no adapted speech model (--acoustic bundled still works)'; fi

# The speech recogniser's listener network (which verb and noun were said), trained on commands spoken by
# espeak-ng (about 40 minutes on one core). The project ships it (mtrnn_lang/data/listener.pt); this rebuilds it.
listener: $(STAMP) audio-tools
	$(BIN)/mtrnn-lang train-listener --threads 1

# espeak-ng (test and benchmark voices) and sox (microphone capture) are Debian packages:
# installed when missing and apt is usable (root); otherwise the speech tests say why they skip.
audio-tools:
	@command -v espeak-ng >/dev/null && command -v sox >/dev/null || \
	  { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq espeak-ng sox >/dev/null) ; } || \
	  echo 'warning: espeak-ng/sox not installed (need root and apt-get); speech tests will skip'

# Re-runs only when a dependency file changed; a second `make setup` does nothing.
$(STAMP): requirements.txt requirements-nodeps.txt $(foreach p,$(PACKAGES),$(p)/setup.py $(p)/package.xml)
	@$(PYTHON) -c 'import sys; assert sys.version_info[:2] == (3, 11), "need Python 3.11, got " + sys.version' 
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps -r requirements-nodeps.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps $(foreach p,$(PACKAGES),-e $(p))
	$(BIN)/python -c 'import rclpy, torch, pybullet, rosbags, pocketsphinx, mtrnn_lang, som_codec, icub_sim_bridge; from icub_sim_bridge.model import pycub_dir; pycub_dir()'
	$(BIN)/python -m mtrnn_lang.learning.kernel || true
	touch $(STAMP)

test: setup
	$(BIN)/python -m pytest

# ruff (ruff.toml) over the workspace and the tests; `make test` runs it too (tests/test_lint.py).
lint: setup
	$(BIN)/python -m ruff check ros_ws/src tests

demo: setup
	$(BIN)/mtrnn-lang demo "lift the ball"

bench: setup
	mkdir -p out && $(BIN)/mtrnn-lang bench --json out/bench.json

# All 486 demonstrations (9 verbs x 9 nouns x 6 locations) to data/demos; resumes.
record: setup
	$(BIN)/mtrnn-lang record --out data/demos
	$(BIN)/mtrnn-lang dataset info data/demos

# Builds the three ament_python packages with colcon against the venv's ROS.
colcon: setup
	cd ros_ws && ../$(BIN)/colcon build --base-paths src

# SOMs and MTRNN on the recorded demonstrations, set 1 and its nine validation combinations held out,
# until the validation RMS has not fallen for 8 checks (400 epochs), the loss levels off (less than 2%
# lower over 100 epochs) or for at most 2200 epochs; resumes an interrupted run. The recipe is the lever
# that did best on the validation actions (RECIPE, docs/levers/README.md: the factorised language code with
# the command at every step and the factorised motor code, a 1-D map per joint, seed 2); the network training ends with (--keep last, runs/set1/checkpoint.pt),
# without optimiser state, becomes the demo's shipped checkpoint. The paper-faithful network is
# `mtrnn-lang train` without --config (lever baseline; `make paper`).
DEMO_CHECKPOINT := ros_ws/src/mtrnn_lang/mtrnn_lang/data/demo_checkpoint.pt
RECIPE := docs/levers/factorised_motor.yaml
train: setup
	$(BIN)/mtrnn-lang train --data data/demos --out runs/set1 --holdout set1 --validation auto --epochs 2200 \
		--stop-relative 0.02 --config $(RECIPE) --keep last \
		--ship $(DEMO_CHECKPOINT) $(if $(wildcard runs/set1/checkpoint.pt),--resume,)
	$(BIN)/mtrnn-lang evaluate --run runs/set1 --data data/demos

# Each lever in docs/levers (one change to the `train` recipe) trained and performed on the validation
# combinations, with and without measured feedback; the table is docs/levers/README.md. Minutes to hours per lever;
# resumes, and a lever measured before is kept (mtrnn-lang levers --again NAME trains it anew).
levers: setup
	$(BIN)/mtrnn-lang levers --data data/demos

# The README's pictures and its "Where it stands" numbers, from the shipped checkpoint (about 10 min).
docs: setup
	$(BIN)/mtrnn-lang docs --data data/demos

# The same recipe with set 2, then set 3, held out (runs/recipe_set2, _set3; resumes), every combination performed
# in physics into docs/other_sets/, and their table in "Where it stands" (over an hour per set).
other-sets: setup
	$(BIN)/mtrnn-lang docs --data data/demos --other-sets set2 set3 --recipe $(RECIPE)

# Every experiment of the paper (hours: many trainings, one per core, through Ray); resumes when rerun.
paper: setup
	$(BIN)/mtrnn-lang paper --data data/demos --out docs/paper --readme README.md

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log out
