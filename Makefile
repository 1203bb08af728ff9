# Thin wrapper: deps, build, demo, test, bench, addon-zip. Everything works on a fresh Debian 12 as root.
BUILD ?= build
JOBS ?= $(shell nproc)
PY := /usr/bin/python3
export PYTHONPATH := $(CURDIR)/$(BUILD)/python:$(PYTHONPATH)

DEBS := g++ cmake make libtbb-dev pybind11-dev libopenimageio-dev openimageio-tools libgtest-dev \
        libbenchmark-dev python3-dev python3-numpy python3-pytest python3-matplotlib blender libembree-dev \
        xvfb xauth imagemagick

.PHONY: deps build test test-native test-python test-blender demo bench addon-zip clean

deps:
	@missing=$$(for p in $(DEBS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "Installing: $$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	fi

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=$(PY) >/dev/null
	cmake --build $(BUILD) -j $(JOBS)
	$(PY) addon/install_module.py $(BUILD)

test: build
	$(MAKE) --no-print-directory test-native test-python test-blender

test-native:
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

test-python:
	$(PY) -m pytest -q tests/python

test-blender:
	@if [ -d tests/blender ] && ls tests/blender/test_*.py >/dev/null 2>&1; then \
	  $(PY) tests/blender/run.py -q; \
	else echo "no blender tests"; fi

demo: build
	$(PY) blend_scenes/render_demo.py --out demo
	mkdir -p docs && cp demo/compare.png docs/demo_compare.png
	@echo "demo: demo/demo.png, demo/demo.exr (multi-step), demo/demo_2steps.png (2 steps), demo/compare.png"

bench: build
	$(BUILD)/native/bench/bench_accel

addon-zip: build
	$(PY) addon/install_module.py $(BUILD) --zip stbvh_render.zip

clean:
	rm -rf $(BUILD)
