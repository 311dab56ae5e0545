# Workspace tasks. `make setup` (implied by demo/test/bench) makes .venv from the pinned
# requirements and builds src/ with colcon; each step is skipped when its inputs are unchanged.
# Paths are anchored at this file's directory, so `make -C` and `make -f` work from anywhere.

SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DELETE_ON_ERROR:
.SUFFIXES:

ROOT := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
VENV := $(ROOT)/.venv
# The pinned ROS wheels are cp311 only.
PYTHON ?= python3
# Stamps live inside what they vouch for, so deleting .venv or install/ invalidates them.
PIP_STAMP := $(VENV)/.requirements.stamp
BUILD_STAMP := $(ROOT)/install/.colcon-build.stamp
COMPILED := $(ROOT)/src/fwds_kinematics/fwds_kinematics/compiled
# The kernels compile these sources: the laws (controllers/) and the models (*_model.py) are
# written once, for both engines.
COMPILED_SOURCES := $(wildcard $(COMPILED)/*.py $(ROOT)/src/fwds_kinematics/fwds_kinematics/controllers/*.py \
                              $(ROOT)/src/fwds_kinematics/fwds_kinematics/both_engines.py \
                              $(ROOT)/src/fwds_kinematics/fwds_kinematics/*_model.py)
KERNEL_STAMP := $(COMPILED)/__pycache__/.kernels.stamp
# With --symlink-install, edits to modules need no rebuild; only what setup.py reads does,
# including which top-level packages exist (src/<pkg>/<pkg>/__init__.py).
BUILD_INPUTS := $(ROOT)/colcon.meta \
	$(wildcard $(ROOT)/src/*/package.xml $(ROOT)/src/*/setup.py $(ROOT)/src/*/setup.cfg \
	           $(ROOT)/src/*/resource/* $(ROOT)/src/*/*/__init__.py \
	           $(ROOT)/src/fwds_bringup/fwds_bringup/config/*)

.PHONY: setup system-packages demo test test-fast bench reproduction links-study cli-doc \
	scenario-figures sweep-figures regions clean distclean

setup: $(BUILD_STAMP) $(KERNEL_STAMP)

$(VENV)/bin/python:
	@$(PYTHON) -c 'import sys; assert sys.version_info[:2] == (3, 11), \
	  f"need Python 3.11 for the cp311 ROS wheels, got {sys.version.split()[0]}; set PYTHON="'
	$(PYTHON) -m venv "$(VENV)"
	@# colcon would otherwise crawl the venv and find the ROS wheels' package.xml files.
	touch "$(VENV)/COLCON_IGNORE"

# requirements-dev.txt includes requirements.txt: the workspace's tests and tools beside what a
# user's install needs.
$(PIP_STAMP): $(ROOT)/requirements.txt $(ROOT)/requirements-dev.txt $(ROOT)/constraints.txt \
              | $(VENV)/bin/python
	"$(VENV)/bin/python" -m pip install --no-input --disable-pip-version-check \
	  --progress-bar off -r "$(ROOT)/requirements-dev.txt" -c "$(ROOT)/constraints.txt"
	touch "$@"

# FWDS_SKIP_OVERLAY: build against the venv only, not against the previous build's install/.
$(BUILD_STAMP): $(PIP_STAMP) $(BUILD_INPUTS)
	cd "$(ROOT)" && FWDS_SKIP_OVERLAY=1 ./fwds-env colcon build --symlink-install \
	  --base-paths src --event-handlers console_cohesion+ summary+
	touch "$@"

# The nodes' numba kernels into numba's disk cache (beside their sources), once: else every
# process of the first run after a clone compiles them at once. numba recompiles a kernel
# whose own source changed, but not one whose callee did (a law in controllers/ inlined in the
# loop's kernels): so when any of the sources changed, the whole cache goes first.
$(KERNEL_STAMP): $(BUILD_STAMP) $(COMPILED_SOURCES)
	find "$(ROOT)/src/fwds_kinematics" -name '*.nbi' -delete -o -name '*.nbc' -delete
	cd "$(ROOT)" && ./fwds-env python -m fwds_kinematics.compiled
	touch "$@"

# --overwrite: a second `make demo` replaces the first run instead of refusing to.
demo: setup
	cd "$(ROOT)" && ./fwds run default --out runs/demo --overwrite

# fwds run --hosts per-robot --link-loss needs iptables, the host tests capture packets with
# tcpdump, and the browser tests open pages in chromium (Debian's packages); as root, install
# what is missing (hosts need root anyway). Without root nothing is installed and the tests
# that need them say why.
SYSTEM_PACKAGES := iptables tcpdump chromium
system-packages:
	@missing="$$(for p in $(SYSTEM_PACKAGES); do command -v $$p >/dev/null || echo $$p; done)"; \
	[ -z "$$missing" ] || [ "$$(id -u)" != 0 ] || \
	  apt-get install -y --no-install-recommends $$missing >/dev/null 2>&1 || \
	  { apt-get update >/dev/null 2>&1 && \
	    apt-get install -y --no-install-recommends $$missing >/dev/null 2>&1; }

# Three sessions: the tests that start no DDS on two workers (independent of each other); the
# engine-equality tests again at each lower numpy dispatch level this CPU allows (numpy's sine
# rounds differently at each; tests/support/dispatch.py); then the tests over DDS one at a time
# (a realtime run's timing is what they check, so nothing else shares the two cores with them).
# All run even when one fails; any failing fails the target. The slowest of each are listed
# at its end: where the CI's time goes.
test: setup system-packages
	cd "$(ROOT)" && failed=0; \
	  ./fwds-env pytest -m "not dds" -n 2 --durations=15 || failed=$$?; \
	  while read -r level; do \
	    NPY_DISABLE_CPU_FEATURES="$$level" ./fwds-env pytest -m engines -n 2 || failed=$$?; \
	  done < <(./fwds-env python -m tests.support.dispatch); \
	  ./fwds-env pytest -m dds --durations=15 || failed=$$?; \
	  exit $$failed

# The tests that start no DDS and run no whole-scenario batch (markers in pyproject.toml):
# under a minute, for the edit-test loop; `make test` still runs everything.
# Two workers: the fast tests are independent of each other and start no DDS.
test-fast: setup
	cd "$(ROOT)" && ./fwds-env pytest -m "not dds and not slow" -n 2

# The batch engine, then sweeps in one process, two workers and Dask-local side by side.
bench: setup
	cd "$(ROOT)" && ./fwds-env python benchmarks/bench_batch.py && \
	  ./fwds-env python benchmarks/bench_sweep.py

# docs/reproduction.md and docs/reproduction/*.png from the shipped scenarios (a test checks
# the checked-in page is what this makes).
reproduction: setup
	cd "$(ROOT)" && ./fwds reproduce

# The shipped reshape scenario's trajectories and position errors, and the shipped crossing
# and gap each without and with the safety filter side by side (the unfiltered ones touch:
# fwds exits 1), which README.md and docs/scenarios.md show.
scenario-figures: setup
	cd "$(ROOT)" && tmp="$$(mktemp -d)" && ./fwds sim reshape --out "$$tmp/run" >/dev/null && \
	  mkdir -p docs/figures && \
	  cp "$$tmp/run/fig4a_trajectories.png" docs/figures/reshape_trajectories.png && \
	  cp "$$tmp/run/fig4c_position_error.png" docs/figures/reshape_position_error.png && \
	  for name in crossing gap; do \
	    ./fwds scenario show "$$name" | sed 's/enabled: true/enabled: false/' \
	      > "$$tmp/$${name}_unfiltered.yaml" && \
	    { ./fwds sim "$$tmp/$${name}_unfiltered.yaml" --out "$$tmp/$$name/off" --no-figures \
	      >/dev/null; test $$? -eq 1; } && \
	    ./fwds sim "$$name" --out "$$tmp/$$name/on" --no-figures >/dev/null && \
	    { ./fwds report "$$tmp/$$name/off/bag" "$$tmp/$$name/on/bag" \
	      --label without_safety with_safety --out "$$tmp/$$name/both" >/dev/null; \
	      test $$? -eq 1; } && \
	    cp "$$tmp/$$name/both/compare_trajectories.png" \
	      "docs/figures/$${name}_with_and_without_safety.png" || exit 1; \
	  done && rm -rf "$$tmp"

# The region of attraction of docs/sweeps/follower_start.yaml, which README.md and
# docs/sweeps.md show.
sweep-figures: setup
	cd "$(ROOT)" && tmp="$$(mktemp -d)" && \
	  ./fwds sweep docs/sweeps/follower_start.yaml --out "$$tmp/sweep" >/dev/null && \
	  cp "$$tmp/sweep/map_robots_follower1_initial_x__robots_follower1_initial_theta_deg.png" \
	    docs/figures/follower_start_region.png && rm -rf "$$tmp"

# docs/regions.md, docs/regions/*.parquet and *.png: each law's region of attraction, gains and
# links, the sweeps of docs/regions/*.yaml (some 3,200 batch runs; minutes on two cores; a
# test checks the checked-in page is what the Parquet files make).
regions: setup
	cd "$(ROOT)" && ./fwds-env python benchmarks/regions_study.py --out docs

# docs/cli.md from the parser and the verbs' docstrings (a test checks the checked-in page is
# what this makes).
cli-doc: setup
	cd "$(ROOT)" && ./fwds-env python -m fwds_bringup.cli_reference docs/cli.md

# docs/links.md and docs/links/*.png: every controller under delay, loss, bursts and outages
# (about 470 batch runs; some 35 minutes on two cores).
links-study: setup
	cd "$(ROOT)" && ./fwds-env python benchmarks/links_study.py --out docs

# Build products and caches; keeps .venv (slow to remake) and runs/ (your results).
clean:
	cd "$(ROOT)" && rm -rf build install log .mypy_cache .ruff_cache .pytest_cache .hypothesis
	cd "$(ROOT)" && find src tests $(wildcard benchmarks) -name __pycache__ -type d -prune \
	  -exec rm -rf {} +

distclean: clean
	rm -rf "$(VENV)" "$(ROOT)/runs" "$(ROOT)/.home"
