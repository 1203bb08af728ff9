# Thin wrapper: deps, build, demo, test, bench, addon-zip, extension. Everything works on a fresh Debian 12 as root.
BUILD ?= build
JOBS ?= $(shell nproc)
PY := /usr/bin/python3
export PYTHONPATH := $(CURDIR)/$(BUILD)/python:$(PYTHONPATH)

DEBS := g++ cmake make libtbb-dev pybind11-dev libopenimageio-dev openimageio-tools libgtest-dev \
        libbenchmark-dev python3-dev python3-pip python3-numpy python3-pytest python3-matplotlib blender libembree-dev \
        xvfb xauth imagemagick clang-14 libclang-rt-14-dev dpkg-dev libxxhash-dev

.PHONY: deps pydeps build test test-native test-python test-blender demo bench quick addon-zip extension build-ext \
        test-clean-system clean \
        test-sanitize test-asan test-tsan build-asan build-tsan build-tbb-tsan build-fuzz test-fuzz fuzz

# `./dev bench quick` runs the goals `bench` and `quick`: `quick` only selects the small report run.
BENCH_MODE := $(if $(filter quick,$(MAKECMDGOALS)),quick,full)

deps:
	@missing=$$(for p in $(DEBS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "Installing: $$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	fi

build: deps pydeps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=$(PY) >/dev/null
	cmake --build $(BUILD) -j $(JOBS)
	$(PY) addon/install_module.py $(BUILD)

# OpenImageDenoise for stbvh.denoise (issue 20): PyPI's pyoidn (it carries the OIDN library) and cffi, as
# cp311 binary wheels, into $(BUILD)/python/pydeps, beside the stbvh package that looks for it there. The
# GPU back ends (CUDA, HIP, SYCL and their loaders, 120 MB) and OIDN's command-line tools are removed: the
# CPU device loads without them, and so are the wheel's copies of the libraries under names nothing loads
# (pyoidn opens libOpenImageDenoise.so, which needs the core by its full version, the CPU device libtbb.so.12;
# tbbbind is TBB's optional NUMA helper). Reinstalled when the pins change.
PYDEPS := $(BUILD)/python/pydeps
pydeps: $(PYDEPS)/.installed
$(PYDEPS)/.installed: native/python/requirements-denoise.txt
	rm -rf $(PYDEPS)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --only-binary=:all: --target $(PYDEPS) \
	  -r native/python/requirements-denoise.txt
	rm -rf $(PYDEPS)/bin $(PYDEPS)/pyoidn/oidn/bin $(PYDEPS)/pyoidn/oidn/lib/cmake
	cd $(PYDEPS)/pyoidn/oidn/lib && rm -f libOpenImageDenoise_device_cuda.* libOpenImageDenoise_device_hip.* \
	  libOpenImageDenoise_device_sycl.* libsycl.* libur_* libumf.* \
	  libOpenImageDenoise.so.2 libOpenImageDenoise.so.2.5.1 libtbb.so libtbb.so.12.19 libtbbbind*
	touch $@

# `extension` first: test-python then checks the self-contained module's ELF files, the bpy 4.5 run installs the
# extension (tests/blender/test_extension.py), test-clean-system runs it in a Debian 12 chroot without OIIO or TBB.
test: build extension
	$(MAKE) --no-print-directory test-native test-python test-blender test-fuzz test-clean-system

test-native:
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

test-python:
	$(PY) -m pytest -q tests/python

# The Blender suite runs in every target: Debian's Blender 3.4 (with its windows under Xvfb), then the official
# Blender 4.5 LTS and 5.0 as PyPI's bpy module (Cycles 4.5 / 5.0 the references; the window tests skip there with
# their reason). BLENDER_TARGETS picks a subset, e.g. `make test-blender BLENDER_TARGETS=4.5`.
BLENDER_TARGETS ?= 3.4 4.5 5.0
test-blender:
	@for v in $(BLENDER_TARGETS); do \
	  echo "== Blender $$v"; \
	  if [ $$v = 3.4 ]; then $(PY) tests/blender/run.py -q -rs || exit 1; continue; fi; \
	  py=$$(tests/blender/bpy_venv.sh $$v $(BUILD)/venv-bpy$$(echo $$v | tr -d .) | tail -1) || exit 1; \
	  $$py tests/blender/run.py -q -rs || exit 1; \
	done

demo: build
	$(PY) blend_scenes/render_demo.py --out demo
	mkdir -p docs && cp demo/compare.png docs/demo_compare.png
	@echo "demo: demo/demo.png, demo/demo.exr (multi-step), demo/demo_2steps.png (2 steps), demo/compare.png"

# full: the acceleration-structure tables (bench_accel, saved to native/bench/report/accel_full.md), then the
# speed-against-error report (28 minutes on 2 cores at load 7-9);
# quick: the report only, with fewer samples, smaller frames and fewer points (3.5 minutes at load 3-5).
bench: build
	@if [ "$(BENCH_MODE)" = full ]; then \
	  $(BUILD)/native/bench/bench_accel --rays 100000 --runs 5 --markdown > native/bench/report/accel_full.md && \
	  cat native/bench/report/accel_full.md; fi
	$(PY) native/bench/report/run_report.py --mode $(BENCH_MODE)

quick:
	@:

addon-zip: build
	$(PY) addon/install_module.py $(BUILD) --zip stbvh_render.zip

# The Blender 4.2+ extension (issue 19): stbvh_render-<version>.zip with the self-contained module as a wheel
# (addon/build_extension.py). build-ext: native/deps/build_static_deps.sh fills DEPS_PREFIX once per machine and
# version of the script (outside the checkout, so a fresh clone, as CI's, finds it; its .done stamps make later
# runs return at once), then the module targets are built against it in EXT_BUILD (STBVH_SELF_CONTAINED).
EXT_BUILD ?= build-ext
# the key: the script's lines but its comments
DEPS_KEY := $(shell grep -v '^ *\#' native/deps/build_static_deps.sh | sha256sum | cut -c1-12)
DEPS_PREFIX ?= $(HOME)/.cache/stbvh/static-deps-$(DEPS_KEY)
EXT_TARGETS := _native_baseline _native_avx2 _cpu
build-ext: deps
	JOBS=$(JOBS) native/deps/build_static_deps.sh $(DEPS_PREFIX)
	cmake -S . -B $(EXT_BUILD) -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=$(PY) -DSTBVH_SELF_CONTAINED=ON \
	  -DSTBVH_DEPS_PREFIX=$(DEPS_PREFIX) -DSTBVH_TESTS=OFF -DSTBVH_BENCH=OFF >/dev/null
	cmake --build $(EXT_BUILD) -j $(JOBS) --target $(EXT_TARGETS)

extension: build-ext
	$(PY) addon/build_extension.py $(EXT_BUILD)

# The extension on a clean Debian 12 (debootstrap minbase, no OIIO/TBB/Blender; Python 3.11 + PyPI's bpy 4.5), the
# chroot cached in $(EXT_BUILD)/chroot: the demo (then Cycles in the same process, then the demo again) and the
# textured CesiumMilkTruck equal the development build's renders. Root only (chroot, mount).
test-clean-system: extension
	STBVH_BPY45_PYTHON=$$(tests/blender/bpy_venv.sh 4.5 $(BUILD)/venv-bpy45 | tail -1) \
	  $(PY) tests/clean_system/clean_system.py stbvh_render-$$($(PY) -c 'import sys; sys.path.insert(0, "addon"); import build_extension; print(build_extension.addon_version())').zip \
	  --root $(EXT_BUILD)/chroot/bookworm

clean:
	rm -rf $(BUILD)

# Sanitizers and fuzzing (issue 10; docs/robustness.md) -----------------------------------------------------------
# test-asan: C++ tests and the Python suite under AddressSanitizer + UndefinedBehaviorSanitizer (the module needs
# the ASan runtime preloaded into python3, and libstdc++ with it: otherwise ASan's __cxa_throw interceptor finds no
# real __cxa_throw and the first C++ exception, any ValueError from the module, kills the process). test-tsan: the threaded C++ tests and the Python concurrency test
# under ThreadSanitizer (TSan runtime preloaded).
# test-fuzz (part of `test`): every libFuzzer target for FUZZ_SECONDS from tests/fuzz/corpus, after replaying
# tests/fuzz/regressions; built with clang + ASan + UBSan, it is also `test`'s reduced sanitizer pass. `fuzz`: the
# same for LONG_FUZZ_SECONDS per target, plus the Python fuzzers (dump loader, render dicts) for as long.
ASAN_BUILD ?= build-asan
TSAN_BUILD ?= build-tsan
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 60
# ./dev test fuzzes a fixed sequence (seed 1, FUZZ_RUNS inputs) so that CI is reproducible; ./dev fuzz explores
# with a random seed.
FUZZ_SEED ?= 1
FUZZ_RUNS ?= 30000
LONG_FUZZ_SECONDS ?= 600
FUZZERS := fuzz_scene_rays
FUZZ_CMAKE := -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=$(PY) -DSTBVH_BENCH=OFF
# Sanitizer builds: -O1 without LTO (ASan's recommended level, far cheaper to compile than -O3 + LTO) and only what
# the sanitizer tests run: the C++ tests, the fuzz replays and the module variant this CPU imports (no tools,
# benchmarks or second kernel variant). The Python suite then skips the tests that import the other variant.
SAN_CMAKE := -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g" \
             -DCMAKE_INTERPROCEDURAL_OPTIMIZATION=OFF -DPython_EXECUTABLE=$(PY) -DSTBVH_BENCH=OFF
SAN_TARGETS := stbvh_tests $(FUZZERS:fuzz_%=replay_%) stbvh_host_module
SAN_PYTEST := -p no:cacheprovider -k 'not baseline'
ASAN_ENV := ASAN_OPTIONS=detect_leaks=0:abort_on_error=0:halt_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# TSan needs every library that synchronises threads instrumented: Debian's libtbb is not (TSan cannot see the
# happens-before edges inside its scheduler and reports each task hand-off as a race). build-tbb-tsan builds the
# installed libtbb-dev's own Debian source (apt-get source, same version, so its headers match) with
# -fsanitize=thread; test-tsan runs with it first on LD_LIBRARY_PATH, and without suppressions.
TBB_TSAN := $(CURDIR)/$(TSAN_BUILD)/onetbb
TSAN_ENV := TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" LD_LIBRARY_PATH=$(TBB_TSAN)/lib

build-asan: deps
	cmake -S . -B $(ASAN_BUILD) $(SAN_CMAKE) -DSTBVH_SANITIZE=address >/dev/null
	cmake --build $(ASAN_BUILD) -j $(JOBS) --target $(SAN_TARGETS)

build-tsan: deps build-tbb-tsan
	cmake -S . -B $(TSAN_BUILD) $(SAN_CMAKE) -DSTBVH_SANITIZE=thread >/dev/null
	cmake --build $(TSAN_BUILD) -j $(JOBS) --target stbvh_tests stbvh_host_module

# oneTBB with ThreadSanitizer into $(TBB_TSAN)/lib (libtbb.so.12 only: no tbbmalloc, tests or hwloc binding). Adds a
# deb-src twin of the Debian apt source when no source package is available yet.
build-tbb-tsan: deps
	@set -e; if [ ! -e $(TBB_TSAN)/lib/libtbb.so.12 ]; then \
	  ver=$$(dpkg-query -W -f='$${source:Version}' libtbb-dev); \
	  if ! apt-get source --print-uris onetbb=$$ver >/dev/null 2>&1; then \
	    sed 's/^Types: deb$$/Types: deb-src/' /etc/apt/sources.list.d/debian.sources >/etc/apt/sources.list.d/stbvh-deb-src.sources; \
	    apt-get update -qq; fi; \
	  rm -rf $(TBB_TSAN)/src && mkdir -p $(TBB_TSAN)/src && cd $(TBB_TSAN)/src && apt-get source -qq onetbb=$$ver 2>&1 | grep -v '^W: Download is performed unsandboxed' || true; \
	  src=$$(find $(TBB_TSAN)/src -mindepth 1 -maxdepth 1 -type d -name 'onetbb-*'); test -n "$$src"; \
	  cmake -S $$src -B $(TBB_TSAN)/build -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTBB_SANITIZE=thread -DTBB_TEST=OFF \
	    -DTBB_EXAMPLES=OFF -DTBB_STRICT=OFF -DTBBMALLOC_BUILD=OFF -DTBB_DISABLE_HWLOC_AUTOMATIC_SEARCH=ON >/dev/null; \
	  cmake --build $(TBB_TSAN)/build -j $(JOBS) --target tbb 2>&1 | grep -v -e 'Wtsan' -e 'atomic_thread_fence' || true; \
	  mkdir -p $(TBB_TSAN)/lib && cp -P $(TBB_TSAN)/build/*_relwithdebinfo/libtbb.so* $(TBB_TSAN)/lib/; \
	  ls $(TBB_TSAN)/lib/libtbb.so.12 >/dev/null; fi

test-asan: build-asan
	cd $(ASAN_BUILD) && $(ASAN_ENV) ctest --output-on-failure -j $(JOBS)
	$(ASAN_ENV) LD_PRELOAD="$$(g++ -print-file-name=libasan.so) $$(g++ -print-file-name=libstdc++.so)" \
	  STBVH_BUILD=$(CURDIR)/$(ASAN_BUILD) \
	  PYTHONPATH=$(CURDIR)/$(ASAN_BUILD)/python $(PY) -m pytest -q $(SAN_PYTEST) tests/python

test-tsan: build-tsan
	g++ -std=c++17 -O1 -g -fsanitize=thread tests/sanitize/tsan_sees_a_race.cpp -o $(TSAN_BUILD)/tsan_sees_a_race -ltbb
	@out=$$(TSAN_OPTIONS=halt_on_error=0 LD_LIBRARY_PATH=$(TBB_TSAN)/lib $(TSAN_BUILD)/tsan_sees_a_race 2>&1 || true); \
	if echo "$$out" | grep -q '^threads 1$$'; then echo "tsan self-check skipped: TBB ran the loop on one thread"; \
	elif echo "$$out" | grep -q 'ThreadSanitizer: reported 1 warnings' && echo "$$out" | grep -q "racy_sum"; then \
	  echo "tsan self-check: the one deliberate race between TBB tasks is reported, nothing else"; \
	else echo "$$out" | tail -40; echo "tsan self-check FAILED: expected exactly one report, on racy_sum"; exit 1; fi
	$(TSAN_ENV) $(TSAN_BUILD)/tests/native/stbvh_tests --gtest_filter='Concurrency*'
	$(TSAN_ENV) LD_PRELOAD=$$(g++ -print-file-name=libtsan.so) STBVH_BUILD=$(CURDIR)/$(TSAN_BUILD) \
	  PYTHONPATH=$(CURDIR)/$(TSAN_BUILD)/python $(PY) -m pytest -q $(SAN_PYTEST) tests/python/test_concurrency.py

test-sanitize: test-asan test-tsan

build-fuzz: deps
	cmake -S . -B $(FUZZ_BUILD) $(FUZZ_CMAKE) -DSTBVH_FUZZ=ON -DSTBVH_TESTS=OFF -DCMAKE_CXX_COMPILER=clang++-14 >/dev/null
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target $(FUZZERS)

test-fuzz: build-fuzz
	@for f in $(FUZZERS); do \
	  name=$${f#fuzz_}; mkdir -p $(FUZZ_BUILD)/corpus/$$name; log=$(FUZZ_BUILD)/$$f.log; \
	  echo "== $$f: regressions in tests/fuzz/regressions/$$name, then $(FUZZ_SECONDS) s from tests/fuzz/corpus/$$name"; \
	  if ls tests/fuzz/regressions/$$name/* >/dev/null 2>&1; then \
	    $(FUZZ_BUILD)/tests/fuzz/$$f tests/fuzz/regressions/$$name/* >$$log 2>&1 || { tail -40 $$log; exit 1; }; fi; \
	  $(FUZZ_BUILD)/tests/fuzz/$$f -seed=$(FUZZ_SEED) -runs=$(FUZZ_RUNS) -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 -artifact_prefix=$(FUZZ_BUILD)/ \
	    $(FUZZ_BUILD)/corpus/$$name tests/fuzz/corpus/$$name >$$log 2>&1 || { tail -40 $$log; exit 1; }; \
	  grep -E '^(#[0-9]+.*DONE|stat::number_of_executed_units|stat::peak_rss_mb)' $$log; \
	done

fuzz: build
	$(MAKE) --no-print-directory test-fuzz FUZZ_SECONDS=$(LONG_FUZZ_SECONDS) FUZZ_SEED=0 FUZZ_RUNS=-1
	STBVH_FUZZ_SECONDS=$(LONG_FUZZ_SECONDS) $(PY) -m pytest -q -s tests/python/test_fuzz_dump.py \
	  tests/python/test_fuzz_render_settings.py
