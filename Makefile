# Thin wrapper over CMake. `make` builds into build/, `make test` runs ctest,
# `make demo` renders the built-in scene, `make bench` runs the benchmarks,
# `make asan` builds and tests with sanitizers into build-asan/.
BUILD ?= build
JOBS  ?= $(shell nproc 2>/dev/null || echo 2)
WERROR ?= 0
CMAKE_FLAGS ?=
# extra ctest arguments for `make test` and `make asan`, e.g. CTEST_ARGS='-E ^test_boundary_'
CTEST_ARGS ?=
# the interpreter the Python module is built for and tested with
PYTHON ?= python3
PYTHON_PATH := $(shell $(PYTHON) -c 'import sys; print(sys.executable)' 2>/dev/null)

.PHONY: all deps configure test demo bench asan clean

all: configure
	cmake --build $(BUILD) -j $(JOBS)

deps:
	@scripts/install-deps
	@PYTHON=$(PYTHON) scripts/install-python-deps

configure: deps
	@if [ ! -f $(BUILD)/CMakeCache.txt ]; then \
	  cmake -S . -B $(BUILD) -DPN_WERROR=$(if $(filter 1,$(WERROR)),ON,OFF) \
	    $(if $(PYTHON_PATH),-DPython3_EXECUTABLE=$(PYTHON_PATH)) $(CMAKE_FLAGS); \
	else \
	  cmake $(BUILD) -DPN_WERROR=$(if $(filter 1,$(WERROR)),ON,OFF) > /dev/null; \
	fi

test: all
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

demo: all
	$(BUILD)/penumbra demo

bench: all
	$(BUILD)/bench/bench_primal
	$(BUILD)/bench/bench_derivative
	$(BUILD)/bench/bench_commit

asan:
	$(MAKE) BUILD=build-asan CMAKE_FLAGS="-DPN_ASAN=ON -DCMAKE_BUILD_TYPE=Debug" test

clean:
	rm -rf $(BUILD) build-asan
