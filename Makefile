# Floating-filament self-folding pipeline.
#   make          build the commands into bin/
#   make test     install what is missing, build, run every test
#   make asan     the test suite under AddressSanitizer and UBSan
#   make sweep    the default sweep (configs/grid.json) into runs/
#   make bench    benchmarks (long; figures go in docs/)
#   make figures  PNG figures into figures/
#   make cascade  the long filament's cascade, rerun into docs/data/ (25 min)
#   make contact-convergence  near contact's models in their limits, into
#                 docs/data/contact-convergence.dat (docs/validation.md
#                 section 10; hours of one core)
#   make fuzz     each file reader's fuzz target for FUZZ_SECONDS (default 60)
#                 under AddressSanitizer and UBSan (docs/fuzzing.md)
#
# Layout: each folder's sources form one library (base -> libbase, solver ->
# libfil, analysis -> libcat, sweep -> libsweep); the command of a folder is
# <command>.c plus its cli_*.c files. base/ is what the others share
# (docs/layout.md). tests/test_*.c are Check suites gathered into one runner.

BUILD   ?= build
BIN     ?= bin
NPROC   := $(shell nproc 2>/dev/null || echo 1)

PKGS    := gsl lapacke jansson hdf5
CC      := gcc
MPICC   := mpicc
# The portable default: x86-64-v3 (AVX2 and FMA, every x86-64 since 2013-2015)
# runs on any cluster node of that age and gives the same records on all of
# them; the kernel's AVX-512 build is added and chosen at run time
# (KERNEL_WIDE; solver/kernel_pick.c, docs/performance.md, "Portable
# builds"). OPT="-O2 -march=native" builds for this machine alone.
OPT     ?= -O2 -march=x86-64-v3
KERNEL_WIDE ?= -march=x86-64-v4
CFLAGS  ?= $(OPT) -g
CFLAGS  += -std=c11 -D_XOPEN_SOURCE=700 -Wall -Wextra -Werror -Wshadow \
           -Ibase -Isolver -Ianalysis -Isweep
DEPS_OK := $(BUILD)/.deps-ok
# KLU (SuiteSparse) and HDF5's high-level library (H5LT, in hdf5's folder)
# have no pkg-config file in Debian 12
PKG_CFLAGS = $(shell pkg-config --cflags $(PKGS)) -I/usr/include/suitesparse
PKG_LIBS   = $(shell pkg-config --libs-only-L hdf5) -lhdf5_hl $(shell pkg-config --libs $(PKGS)) \
             -lklu -lm
CHECK_CFLAGS = $(shell pkg-config --cflags check)
CHECK_LIBS   = $(shell pkg-config --libs check)
VERSION := $(shell git describe --always --dirty 2>/dev/null || echo unknown)
# Run files record base_version() (base/error.c): that object is rebuilt
# whenever the version changes, not only when error.c does.
VERSION_STAMP := $(BUILD)/version.stamp
$(shell mkdir -p $(BUILD) && (echo '$(VERSION)' | cmp -s - $(VERSION_STAMP) || echo '$(VERSION)' > $(VERSION_STAMP)))

BASE_LIB     := $(wildcard base/*.c)
SOLVER_CLI   := solver/filament.c $(wildcard solver/cli_*.c)
SOLVER_LIB   := $(filter-out $(SOLVER_CLI),$(wildcard solver/*.c))
ANALYSIS_CLI := $(wildcard analysis/catalogue.c analysis/cli_*.c)
ANALYSIS_LIB := $(filter-out $(ANALYSIS_CLI),$(wildcard analysis/*.c))
SWEEP_CLI    := $(wildcard sweep/sweep.c sweep/cli_*.c)
SWEEP_LIB    := $(filter-out $(SWEEP_CLI),$(wildcard sweep/*.c))
TEST_SRC     := $(wildcard tests/test_*.c)
BENCH_SRC    := $(wildcard bench/bench_*.c)
BENCHES      := $(patsubst bench/%.c,$(BUILD)/bench/%,$(BENCH_SRC))

obj = $(patsubst %.c,$(BUILD)/%.o,$(1))
LIBBASE  := $(BUILD)/libbase.a
LIBFIL   := $(BUILD)/libfil.a
LIBCAT   := $(BUILD)/libcat.a
LIBSWEEP := $(BUILD)/libsweep.a
LIBS_ALL := $(LIBCAT) $(LIBFIL) $(LIBBASE)

PROGRAMS := $(BIN)/filament $(if $(ANALYSIS_CLI),$(BIN)/catalogue) $(if $(SWEEP_CLI),$(BIN)/sweep)
TEST_RUNNER := $(BUILD)/tests/run_tests

.PHONY: all deps test asan fuzz fuzz-targets sweep bench figures tradeoff cascade \
        contact-convergence clean
all: $(PROGRAMS)

deps: $(DEPS_OK)
$(DEPS_OK): tools/install-deps
	@tools/install-deps
	@mkdir -p $(@D) && touch $@

$(BUILD)/base/error.o: $(VERSION_STAMP)

$(BUILD)/%.o: %.c | $(DEPS_OK)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PKG_CFLAGS) -DFIL_VERSION='"$(VERSION)"' -MMD -MP -c $< -o $@

$(BUILD)/sweep/%.o: sweep/%.c | $(DEPS_OK)
	@mkdir -p $(@D)
	$(MPICC) $(CFLAGS) $(PKG_CFLAGS) -DFIL_VERSION='"$(VERSION)"' -MMD -MP -c $< -o $@

$(BUILD)/tests/fuzz/%.o: tests/fuzz/%.c | $(DEPS_OK)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PKG_CFLAGS) -Itests -MMD -MP -c $< -o $@

$(BUILD)/tests/%.o: tests/%.c $(BUILD)/tests/suites.h | $(DEPS_OK)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PKG_CFLAGS) $(CHECK_CFLAGS) -I$(BUILD)/tests -MMD -MP -c $< -o $@

$(LIBBASE): $(call obj,$(BASE_LIB))
	@rm -f $@; ar rcs $@ $^
# kernel.c and tree.c once more for AVX-512, their names ending in _wide
# (solver/kernel_build.h)
KERNEL_WIDE_OBJ := $(BUILD)/solver/kernel_wide.o $(BUILD)/solver/tree_wide.o
$(BUILD)/solver/%_wide.o: solver/%.c | $(DEPS_OK)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(KERNEL_WIDE) -DFIL_KERNEL_WIDE $(PKG_CFLAGS) -MMD -MP -c $< -o $@
$(LIBFIL): $(call obj,$(SOLVER_LIB)) $(KERNEL_WIDE_OBJ)
	@rm -f $@; ar rcs $@ $^
$(LIBCAT): $(call obj,$(ANALYSIS_LIB))
	@rm -f $@; ar rcs $@ $^
$(LIBSWEEP): $(call obj,$(SWEEP_LIB))
	@rm -f $@; ar rcs $@ $^

$(BIN)/filament: $(call obj,$(SOLVER_CLI)) $(LIBFIL) $(LIBBASE)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -o $@ $^ $(PKG_LIBS)
$(BIN)/catalogue: $(call obj,$(ANALYSIS_CLI)) $(LIBS_ALL)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -o $@ $^ $(PKG_LIBS)
$(BIN)/sweep: $(call obj,$(SWEEP_CLI)) $(LIBSWEEP) $(LIBS_ALL)
	@mkdir -p $(@D)
	$(MPICC) $(CFLAGS) -o $@ $^ $(PKG_LIBS)

# The runner calls every `Suite *name_suite(void)` that a test file defines.
$(BUILD)/tests/suites.h: $(TEST_SRC)
	@mkdir -p $(@D)
	@sed -n 's/^Suite \*\([a-z0-9_]*_suite\)(void).*/SUITE(\1)/p' $(TEST_SRC) > $@.tmp
	@cmp -s $@.tmp $@ && rm $@.tmp || mv $@.tmp $@

$(TEST_RUNNER): $(call obj,$(TEST_SRC) tests/run_tests.c tests/testutil.c tests/h5edit.c) $(if $(SWEEP_LIB),$(LIBSWEEP)) $(LIBS_ALL)
	$(CC) $(CFLAGS) -o $@ $^ $(PKG_LIBS) $(CHECK_LIBS)

# Each bench/bench_NAME.c is one benchmark program; tools/bench runs them all.
# Their own loops (bench_kernel's peak of the core) are this machine's.
$(BUILD)/bench/%.o: OPT := -O2 -march=native
$(BUILD)/bench/%: $(BUILD)/bench/%.o $(LIBS_ALL)
	$(CC) $(CFLAGS) -o $@ $^ $(PKG_LIBS)
# The catalogue's benchmark writes through the sweep's store (store.c and
# record.c need no MPI).
$(BUILD)/bench/bench_catalogue: $(BUILD)/bench/bench_catalogue.o $(LIBSWEEP) $(LIBS_ALL)
	$(CC) $(CFLAGS) -o $@ $^ $(PKG_LIBS)

# Tests run the commands in $(BIN); FIL_TEST_FAST keeps the suite within minutes.
MPI_ENV := OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
# Without SUITES the slow suites run in a second runner beside the others,
# one per core: the whole suite in about half the time on two cores.
SLOW_SUITES := stepping rest long
TEST_ENV = $(MPI_ENV) FIL_BIN=$(abspath $(BIN)) CK_DEFAULT_TIMEOUT=900
test: $(PROGRAMS) $(TEST_RUNNER)
ifeq ($(SUITES),)
	@$(TEST_ENV) $(TEST_RUNNER) $(SLOW_SUITES) > $(BUILD)/tests/slow.log 2>&1 & slow=$$!; \
	$(TEST_ENV) $(TEST_RUNNER) $(addprefix !,$(SLOW_SUITES)); rc=$$?; \
	wait $$slow; rc_slow=$$?; cat $(BUILD)/tests/slow.log; \
	[ $$rc = 0 ] && [ $$rc_slow = 0 ]
else
	$(TEST_ENV) $(TEST_RUNNER) $(SUITES)
endif

asan:
	$(MAKE) BUILD=build-asan BIN=build-asan/bin \
	    OPT="-O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined" \
	    test SUITES="$(ASAN_SUITES)"

# Each reader's libFuzzer target, tests/fuzz/fuzz_NAME.c, with its seeds
# in tests/fuzz/NAME/corpus: clang instruments every object (the sweep's
# through mpicc's OMPI_CC) in build-fuzz/, and tools/fuzz runs the targets
# one after another. The HDF5 targets get the structure-aware mutator; the
# others (JSON, the sweep's log of records) libFuzzer's own.
FUZZ_SECONDS ?= 60
FUZZ_BUILD   := build-fuzz
FUZZ_JSON    := scene grid part
FUZZ_HDF5    := runfile checkpoint catalogue
FUZZ_LINK     = $(call obj,tests/fuzz/fuzz.c $(filter-out analysis/catalogue.c,$(ANALYSIS_CLI))) \
                $(LIBSWEEP) $(LIBS_ALL)
ifeq ($(FUZZ),1)
CC  := clang
OPT := -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined \
       -fno-sanitize-recover=undefined
# The pair sums' vector code and its choice at run time are GCC's
# (__builtin_shuffle, its pragmas, __builtin_cpu_supports of a level): they
# read no file, and are built by gcc without instrumentation.
FUZZ_GCC := $(call obj,solver/kernel.c solver/tree.c solver/kernel_pick.c) $(KERNEL_WIDE_OBJ)
$(FUZZ_GCC): CC := gcc
$(FUZZ_GCC): OPT := -O2 -march=x86-64-v3
endif
fuzz:
	@tools/install-deps fuzz
	OMPI_CC=clang $(MAKE) BUILD=$(FUZZ_BUILD) BIN=$(FUZZ_BUILD)/bin FUZZ=1 fuzz-targets
	tools/fuzz $(FUZZ_BUILD)/fuzz $(FUZZ_SECONDS) $(FUZZ_JSON) $(FUZZ_HDF5)

fuzz-targets: $(addprefix $(BUILD)/fuzz/,$(FUZZ_JSON) $(FUZZ_HDF5))
$(addprefix $(BUILD)/fuzz/,$(FUZZ_JSON)): $(BUILD)/fuzz/%: $(BUILD)/tests/fuzz/fuzz_%.o $(FUZZ_LINK)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -fsanitize=fuzzer -o $@ $^ $(PKG_LIBS)
$(addprefix $(BUILD)/fuzz/,$(FUZZ_HDF5)): $(BUILD)/fuzz/%: $(BUILD)/tests/fuzz/fuzz_%.o \
        $(call obj,tests/fuzz/h5mutate.c tests/h5edit.c) $(FUZZ_LINK)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -fsanitize=fuzzer -o $@ $^ $(PKG_LIBS)

sweep: $(PROGRAMS)
	@mkdir -p runs
	$(MPI_ENV) mpirun -np $(NPROC) $(BIN)/sweep configs/grid.json

bench: $(PROGRAMS) $(BENCHES)
	BUILD=$(BUILD) BIN=$(BIN) tools/bench

figures: $(PROGRAMS)
	tools/figures

tradeoff: $(PROGRAMS)
	tools/tradeoff

cascade: $(PROGRAMS)
	tools/cascade

contact-convergence: $(PROGRAMS)
	tools/contact-convergence

clean:
	rm -rf $(BUILD) build-asan $(FUZZ_BUILD) $(BIN)

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
