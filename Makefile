# The two commands a new machine needs: `make bench` and `make test`. Both install what is
# missing first (scripts/setup.sh), then build and run.

CARGO ?= cargo

.PHONY: setup build test bench check clean

setup:
	@./scripts/setup.sh

build: setup
	$(CARGO) build --release

# All tests, in release mode, with the Khronos validation layers on (any validation error fails).
test: setup
	VKXFORM_VALIDATION=1 $(CARGO) test --release

# The benchmark on the default device: GPU against glam (1 thread, all cores) and memcpy.
bench: setup
	$(CARGO) run --release -- bench

# Formatting and lints, as CI runs them.
check:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --release --all-targets -- -D warnings

clean:
	$(CARGO) clean
