# Entry points: make (release binary build/shadowlayers), make demo, make test, make deps.
PACKAGES := pkg-config cmake gcc make libembree-dev libopenexr-dev openexr libpng-dev zlib1g-dev openmpi-bin libopenmpi-dev
# The fuzz targets (make fuzz) need clang and its libFuzzer runtime.
FUZZ_PACKAGES := clang libfuzzer-14-dev libclang-rt-14-dev
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

.PHONY: all build deps deps-browser deps-compositors deps-fuzz fuzz demo test test-release test-sanitize bench clean format

all: build

# The release build is profile-guided: an instrumented binary (build-pgo/)
# renders the project's own scenes (tools/pgo-train.sh), then build/ is
# compiled with those counts. PGO=0 builds without it.
PGO ?= 1
ifeq ($(PGO),0)
build:
	@cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSL_PGO= >/dev/null
	@cmake --build build -j $(JOBS)
else
build:
	@cmake -S . -B build-pgo -DCMAKE_BUILD_TYPE=Release -DSL_PGO=generate \
	    -DSL_PGO_DIR=$(CURDIR)/build-pgo/profile >/dev/null
	@cmake --build build-pgo -j $(JOBS) --target shadowlayers
	@sh tools/pgo-train.sh build-pgo/shadowlayers $(CURDIR)/build-pgo/profile
	@cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSL_PGO=use \
	    -DSL_PGO_DIR=$(CURDIR)/build-pgo/profile >/dev/null
	@cmake --build build -j $(JOBS)
endif

deps:
	@sh tools/deps.sh $(PACKAGES)

deps-browser:
	@sh tools/deps-browser.sh

# Blender, oiiotool and Xvfb for the compositor tests (they skip without them).
deps-compositors:
	@sh tools/deps-compositors.sh

deps-fuzz:
	@sh tools/deps.sh $(FUZZ_PACKAGES)

# Every libFuzzer target of fuzz/ for FUZZ_SECONDS each (default 60), seed
# FUZZ_SEED (default 1), one after the other; fails on a crash, leak or hang.
fuzz: deps deps-fuzz
	@FUZZ_SECONDS=$(FUZZ_SECONDS) FUZZ_SEED=$(FUZZ_SEED) JOBS=$(JOBS) bash tools/fuzz.sh

demo: deps build
	@mkdir -p out
	./build/shadowlayers render scenes/demo.pbrt -o out/demo.exr

# The whole suite in release, then the unit tests again under ASan and UBSan.
test: deps deps-browser deps-compositors test-release test-sanitize

test-release: build
	cd build && ctest --output-on-failure -j $(JOBS)

test-sanitize:
	@cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSL_SANITIZE=ON >/dev/null
	@cmake --build build-sanitize -j $(JOBS)
	cd build-sanitize && SL_TEST_QUICK=1 ctest --output-on-failure -j $(JOBS)

# Benchmarks: tables and plots in docs/BENCHMARKS.md; never part of the tests.
bench: deps build
	@bash bench/run.sh

format:
	clang-format -i src/*/*.c src/*/*.h tests/*.c tests/*.h bench/*.c fuzz/*.c fuzz/*.h

clean:
	rm -rf build build-pgo build-sanitize build-fuzz out
