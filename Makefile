# Triage: every target sets itself up on a fresh Debian 12 machine (tools/setup-deps.sh).
#   make demo   cook the built-in content, render it headless, write the report (build/demo/)
#   make test   build and run every test: release, ASan + UBSan, ThreadSanitizer (streaming and
#               residency), 60 s of each fuzzer
#   make bench  run the Google Benchmark programs, JSON in build/bench/
#   make measure the measurements that take minutes (ctest label measure: the perception
#               tables judged by Butteraugli on ../shared/content, the full-size mesh
#               comparisons), their tables in the log and build/measure/
#   make lint   clang-tidy over the sources; fails on findings
#   make format clang-format every source in place
#   make test-debug / make test-asan   the same tests in the debug / ASan+UBSan builds
#   make fuzz   the libFuzzer targets, FUZZ_SECONDS each (default 60)
#   make sponza cook the Dabrovic Sponza (../shared/content) and compare the policies on it
#   make view   after make demo: the gallery in a window (triage-view, docs/viewer.md)
JOBS ?= $(shell nproc)

.PHONY: deps build test demo sponza view bench measure lint format check-format test-debug test-asan test-tsan fuzz clean

deps:
	@bash tools/setup-deps.sh

build: deps
	cmake --preset release
	cmake --build --preset release -j $(JOBS)

# Every test: the release suite, the same suite in the ASan + UBSan build, the streaming and
# residency tests under ThreadSanitizer, each fuzzer 60 s.
test: build
	ctest --preset release
	$(MAKE) --no-print-directory test-asan
	$(MAKE) --no-print-directory test-tsan
	FUZZ_SECONDS=60 $(MAKE) --no-print-directory fuzz

demo: build
	bash tools/demo.sh build

sponza: build
	bash tools/sponza.sh build

view: build
	@test -f build/demo/gallery.pack || { echo "no build/demo/gallery.pack: run make demo first" >&2; exit 1; }
	build/bin/triage-view --pack build/demo/gallery.pack --path walk --play

bench: build
	bash tools/bench.sh build

measure: build
	ctest --preset measure

lint: build
	bash tools/lint.sh build

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

check-format:
	clang-format --dry-run --Werror $$(git ls-files '*.cpp' '*.h')

test-debug: deps
	cmake --preset debug
	cmake --build --preset debug -j $(JOBS)
	ctest --preset debug

fuzz: deps
	bash tools/fuzz.sh

test-asan: deps
	cmake --preset asan
	cmake --build --preset asan -j $(JOBS)
	ctest --preset asan

# The streaming's worker threads and the residency pipeline under ThreadSanitizer.
test-tsan: deps
	cmake --preset tsan
	cmake --build --preset tsan -j $(JOBS)
	ctest --preset tsan

clean:
	rm -rf build build-debug build-asan build-tsan
