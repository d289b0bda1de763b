# The two commands a new machine needs: `make bench` and `make test`. Both install what is
# missing first (scripts/setup.sh), then build and run.

CARGO ?= cargo

.PHONY: setup build test test-python bench check clean

setup:
	@./scripts/setup.sh

build: setup
	$(CARGO) build --release

# All tests, in release mode, with the Khronos validation layers on (any validation error fails),
# then the Python package's: a virtual environment (cached outside the tree), the wheel built
# with maturin, and its pytest suite (Ray and Dask included); laspy's real LAS/LAZ files are fetched
# first (scripts/testdata.sh, cached outside the tree).
test: setup
	./scripts/testdata.sh
	VKXFORM_VALIDATION=1 $(CARGO) test --release
	VKXFORM_VALIDATION=1 ./scripts/python.sh test

# The benchmark on the default device: GPU against glam (1 thread, all cores) and memcpy.
bench: setup
	$(CARGO) run --release -- bench
	./scripts/python.sh bench

# The Python suite alone (the Rust library built as the wheel needs it).
test-python: setup
	VKXFORM_VALIDATION=1 ./scripts/python.sh test

# Formatting and lints, as CI runs them.
check:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings
	$(CARGO) clippy --release --lib --no-default-features -- -D warnings

clean:
	$(CARGO) clean
