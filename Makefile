# sortflow: the two commands.
#   make demo   install what is missing, build, run the demo case, print where results are
#   make test   install what is missing, build, run the whole test suite through ctest
# Other targets: make build, make deps, make bench, make clean.

BUILD ?= build
JOBS  ?= $(shell nproc 2>/dev/null || echo 2)
DEMO_CASE ?= cases/jig/demo.toml

.PHONY: demo test build deps configure bench clean format

deps:
	@bash scripts/setup-deps

configure: deps
	@bash scripts/configure $(BUILD)

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

test: build
	@bash scripts/run-tests $(BUILD)

demo: build
	@bash scripts/demo $(BUILD) $(DEMO_CASE)

bench: build
	@bash scripts/run-benchmarks $(BUILD)

format:
	@find core fluid_fem contact_nscd coupling cases app bench tests -name '*.h' -o -name '*.cpp' | xargs clang-format -i

clean:
	rm -rf $(BUILD)
