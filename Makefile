# trajset_ros: the two commands a new user runs are `make demo` and `make test`.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.trajset-stamp
MSGS_SRC := msg_defs/trajset_msgs
MSGS_BUILD := build/trajset_msgs
MSGS_FILES := $(wildcard $(MSGS_SRC)/CMakeLists.txt $(MSGS_SRC)/package.xml $(MSGS_SRC)/msg/*.msg $(MSGS_SRC)/srv/*.srv)
# DDS stays on this host for everything started from here.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: venv ament-index test lint typecheck pytest demo bench clean

venv: $(STAMP)

$(STAMP): requirements.txt requirements-av2.txt requirements-dev.txt requirements-msgs.txt \
		setup.py package.xml $(MSGS_FILES)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q -r requirements.txt -r requirements-dev.txt
	$(BIN)/pip install -q --no-deps -r requirements-av2.txt
	$(BIN)/pip install -q -r requirements-msgs.txt
	@# The interface package trajset_msgs: cmake + gcc, installed into the venv prefix.
	rm -rf $(MSGS_BUILD) && mkdir -p $(MSGS_BUILD)
	PATH="$(abspath $(BIN)):$$PATH" cmake -S $(MSGS_SRC) -B $(MSGS_BUILD) -DBUILD_TESTING=OFF \
		-DCMAKE_INSTALL_PREFIX="$(abspath $(VENV))" -DCMAKE_PREFIX_PATH="$(abspath $(VENV))" \
		-DPython3_EXECUTABLE="$(abspath $(BIN))/python" > $(MSGS_BUILD)/cmake.log \
		|| (tail -40 $(MSGS_BUILD)/cmake.log; exit 1)
	PATH="$(abspath $(BIN)):$$PATH" cmake --build $(MSGS_BUILD) -j 2 > $(MSGS_BUILD)/build.log \
		|| (tail -40 $(MSGS_BUILD)/build.log; exit 1)
	cmake --install $(MSGS_BUILD) > $(MSGS_BUILD)/install.log
	$(BIN)/python -c "import trajset_msgs.msg, trajset_msgs.srv"
	$(BIN)/pip install -q --no-deps --no-build-isolation -e .
	$(MAKE) --no-print-directory ament-index
	@! $(BIN)/pip show -q torch 2>/dev/null || (echo "torch must not be in the venv" && exit 1)
	touch $(STAMP)

# The venv prefix as an ament prefix (what colcon's install/ would hold), so that
# ament_index_python.get_package_share_directory('trajset_ros') and launch_ros find the package:
# the index entry, share/trajset_ros (package.xml, config and launch linked to the checkout, as
# pip's editable install links the code), lib/trajset_ros/<executable>, and a .pth line that
# appends the venv to AMENT_PREFIX_PATH in every interpreter of the venv.
ament-index:
	$(eval PURELIB := $(shell $(BIN)/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"))
	mkdir -p $(VENV)/share/ament_index/resource_index/packages $(VENV)/share/trajset_ros \
		$(VENV)/lib/trajset_ros
	cp resource/trajset_ros $(VENV)/share/ament_index/resource_index/packages/trajset_ros
	ln -sfn $(abspath package.xml) $(VENV)/share/trajset_ros/package.xml
	ln -sfn $(abspath config) $(VENV)/share/trajset_ros/config
	ln -sfn $(abspath launch) $(VENV)/share/trajset_ros/launch
	for exe in trajset_node trajset_lifecycle_node; do \
		ln -sf ../../bin/$$exe $(VENV)/lib/trajset_ros/$$exe; done
	printf '%s\n' "import os, sys; p = [e for e in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if e]; os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join(p + ([] if sys.prefix in p else [sys.prefix]))" \
		> $(PURELIB)/trajset_ament_prefix.pth

lint: venv
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: venv
	$(BIN)/mypy trajset_ros

pytest: venv
	$(BIN)/python -m pytest -q

test: lint typecheck pytest

demo: venv
	$(BIN)/trajset demo --out demo_out

bench: venv
	for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .mypy_cache .pytest_cache .ruff_cache demo_out
