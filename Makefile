# dewing: the two set-up commands on a fresh machine are `make demo` and `make test`.
PYTHON ?= python3
JOBS ?= 2
BUILD_CPP := build/cpp
BUILD_ASAN := build/asan
OUT ?= output/demo

.PHONY: setup install cpp cpp-test asan-test py-test test demo bench lint clean

setup:
	PYTHON=$(PYTHON) bash scripts/setup.sh

# The package as a user gets it (pip install . from the source tree).
install: setup
	$(PYTHON) -m pip install -q --no-build-isolation --disable-pip-version-check .

cpp: setup
	cmake -S . -B $(BUILD_CPP) -DCMAKE_BUILD_TYPE=Release -DDEWING_BUILD_TESTS=ON -DDEWING_STRICT=ON >/dev/null
	cmake --build $(BUILD_CPP) -j $(JOBS)

cpp-test: cpp
	cd $(BUILD_CPP) && ctest --output-on-failure -j $(JOBS)

# The C++ tests under AddressSanitizer + UndefinedBehaviorSanitizer: a Debug build (Eigen's and
# libstdc++'s assertions on) at -O1 so that the solver tests stay quick. Warnings are errors in
# the Release build (cpp); at -O1 GCC 12 reports false maybe-uninitialized inside Eigen.
asan-test: setup
	cmake -S . -B $(BUILD_ASAN) -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g -D_GLIBCXX_ASSERTIONS" -DDEWING_BUILD_TESTS=ON -DDEWING_SANITIZE=ON >/dev/null
	cmake --build $(BUILD_ASAN) -j $(JOBS)
	cd $(BUILD_ASAN) && ctest --output-on-failure -j $(JOBS)

py-test: install
	$(PYTHON) -m pytest -q -ra tests/python

# Style: ruff on the Python (pyproject.toml [tool.ruff]), clang-format on the C++ (.clang-format).
CXX_SOURCES = $(shell git ls-files 'cpp/*.h' 'cpp/*.cpp' 'bindings/*.h' 'bindings/*.cpp' 'tests/cpp/*.h' 'tests/cpp/*.cpp' 2>/dev/null)
lint: setup
	$(PYTHON) -m ruff check python tests benchmarks
	clang-format --dry-run --Werror $(CXX_SOURCES)

# Every test: the style checks, C++ (Release, warnings as errors), C++ under the sanitizers,
# then Python.
test: lint cpp-test asan-test py-test

demo: install
	$(PYTHON) -m dewing.demo --output $(OUT)

bench: install
	$(PYTHON) benchmarks/bench_fe.py
	$(PYTHON) benchmarks/bench_fv.py --preset quick --steps 20 --repeats 3

clean:
	rm -rf build output
