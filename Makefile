# sdc build. Plain GNU make; configurations: config=release (default) | debug | sanitize.
#   make                  library (static + shared), the sdc program, sdc.pc
#   make test             build and run the test suite (prints "N passed, N failed")
#   make check            test suite in release and sanitize configurations
#   make bench            build the benchmarks (run them from bench/)
#   make python           the Python package, in place: PYTHONPATH=build/<config>/python
#   make fuzz             libFuzzer over every tests/fuzz/ harness, FUZZ_SECONDS each (clang;
#                         docs/fuzzing.md); `make test` replays their corpora without it
#   make install PREFIX=/usr/local DESTDIR=
# Sources are discovered by glob: src/<module>/*.c is the library, tools/sdc/*.c the CLI,
# tests/test_*.c one test program each, bench/*.c one benchmark program each.

config  ?= release
PREFIX  ?= /usr/local
DESTDIR ?=
VERSION := 0.1.0

CC      ?= cc
CXX     ?= c++
BUILD   := build/$(config)

WARN    := -Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wno-unused-parameter
BASE    := -std=c11 -D_POSIX_C_SOURCE=200809L -fPIC -fopenmp -Iinclude -Isrc $(WARN)
ifeq ($(config),release)
  OPT := -O2 -g -DNDEBUG
else ifeq ($(config),debug)
  OPT := -O0 -g3
else ifeq ($(config),sanitize)
  OPT := -O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
else
  $(error unknown config '$(config)': use release, debug or sanitize)
endif
CFLAGS_ALL := $(BASE) $(OPT) $(CFLAGS)
LDFLAGS_ALL := -fopenmp $(filter -fsanitize=%,$(OPT)) $(LDFLAGS)
LIBS    := -lm

LIB_SRC   := $(sort $(wildcard src/*/*.c))
LIB_OBJ   := $(LIB_SRC:%.c=$(BUILD)/%.o) $(BUILD)/gen/builtin_models.o
# Built-in models: every models/*.sdcnn is embedded in the library under its base name
# (sdc_nn_model_builtin; tools/embed/bin2c.c writes the C table).
MODELS    := $(sort $(wildcard models/*.sdcnn))
BIN2C     := $(BUILD)/host/bin2c
TOOL_SRC  := $(sort $(wildcard tools/sdc/*.c))
TOOL_OBJ  := $(TOOL_SRC:%.c=$(BUILD)/%.o)
TEST_SRC  := $(sort $(wildcard tests/test_*.c))
TEST_BIN  := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
TESTLIB_SRC := $(sort $(wildcard tests/support/*.c))
TESTLIB_OBJ := $(TESTLIB_SRC:%.c=$(BUILD)/%.o)
# Fuzz harnesses: tests/fuzz/fuzz_T.c, one per reader. `make test` links each with the replay
# driver (tests/fuzz/replay.c) as $(BUILD)/tests/fuzz/replay_T, run over its corpus and crashes.
FUZZ_SRC  := $(sort $(wildcard tests/fuzz/fuzz_*.c))
FUZZ_TARGETS := $(FUZZ_SRC:tests/fuzz/fuzz_%.c=%)
REPLAY_BIN := $(FUZZ_TARGETS:%=$(BUILD)/tests/fuzz/replay_%)
# Allocation-failure injection: tests/fault/test_T.c, each linked with the allocator wrapped
# (FAULT_WRAP) so that the n-th allocation can be made to fail; `make test` runs them
# (docs/fuzzing.md, "Allocation failures").
FAULT_SRC := $(sort $(wildcard tests/fault/test_*.c))
FAULT_BIN := $(FAULT_SRC:tests/fault/%.c=$(BUILD)/tests/fault/%)
FAULT_WRAP := -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free,--wrap=posix_memalign
# the wrappers themselves (tests/fault/alloc_wrap.c), linked into each of them
FAULT_OBJ := $(BUILD)/tests/fault/alloc_wrap.o
BENCH_SRC := $(sort $(wildcard bench/*.c))
BENCH_BIN := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%)

STATIC  := $(BUILD)/libsdc.a
SHARED  := $(BUILD)/libsdc.so.$(VERSION)
PROG    := $(BUILD)/sdc
PC      := $(BUILD)/sdc.pc

.PHONY: all lib test check bench fuzz install clean python mpi
.SECONDARY:
all: lib $(PROG) $(PC)
lib: $(STATIC) $(SHARED)

$(BUILD)/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -MMD -MP -c $< -o $@

$(BIN2C): tools/embed/bin2c.c
	@mkdir -p $(dir $@)
	$(CC) -std=c11 -O2 $(WARN) -o $@ $<

$(BUILD)/gen/builtin_models.c: $(MODELS) $(BIN2C) Makefile
	@mkdir -p $(dir $@)
	$(BIN2C) $@ $(foreach f,$(MODELS),$(basename $(notdir $(f)))=$(f))

$(BUILD)/gen/builtin_models.o: $(BUILD)/gen/builtin_models.c
	$(CC) $(CFLAGS_ALL) -c $< -o $@

$(STATIC): $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

$(SHARED): $(LIB_OBJ)
	$(CC) -shared -Wl,-soname,libsdc.so.0 -o $@ $^ $(LDFLAGS_ALL) $(LIBS)
	ln -sf libsdc.so.$(VERSION) $(BUILD)/libsdc.so.0
	ln -sf libsdc.so.$(VERSION) $(BUILD)/libsdc.so

# PNG pictures for `sdc svr predict IMAGE.png` (Debian's libpng-dev). Optional: the library
# never needs it, and a program built without it says so when given a PNG.
HAVE_LIBPNG := $(shell printf '\043include <png.h>\nint main(void){return !png_access_version_number();}\n' | $(CC) -x c - -lpng -o /dev/null >/dev/null 2>&1 && echo 1)
PNG_CFLAGS := $(if $(HAVE_LIBPNG),-DSDC_WITH_LIBPNG,)
PNG_LIBS := $(if $(HAVE_LIBPNG),-lpng,)
$(BUILD)/tools/sdc/png_read.o: tools/sdc/png_read.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(PNG_CFLAGS) -MMD -MP -c $< -o $@

$(PROG): $(TOOL_OBJ) $(STATIC)
	$(CC) -o $@ $(TOOL_OBJ) $(STATIC) $(LDFLAGS_ALL) $(LIBS) $(PNG_LIBS)

# sdc-mpi: the same program with data-parallel `sdc train` over MPI (Open MPI from Debian:
# libopenmpi-dev, openmpi-bin; docs/training.md). Optional: the library never needs MPI.
MPICC   ?= mpicc
MPI_PROG := $(BUILD)/sdc-mpi
MPI_OBJ := $(TOOL_SRC:%.c=$(BUILD)/mpi/%.o)
$(BUILD)/mpi/%.o: %.c
	@mkdir -p $(dir $@)
	$(MPICC) $(CFLAGS_ALL) $(PNG_CFLAGS) -DSDC_WITH_MPI -MMD -MP -c $< -o $@
$(MPI_PROG): $(MPI_OBJ) $(STATIC)
	$(MPICC) -o $@ $(MPI_OBJ) $(STATIC) $(LDFLAGS_ALL) $(LIBS) $(PNG_LIBS)
mpi: $(MPI_PROG)
# `make test` builds and tests sdc-mpi where an MPI compiler with its headers is installed
HAVE_MPI := $(shell printf '\043include <mpi.h>\nint main(void){return 0;}\n' | $(MPICC) -x c - -o /dev/null >/dev/null 2>&1 && echo 1)
TEST_MPI := $(if $(HAVE_MPI),$(MPI_PROG),)

$(BUILD)/tests/%: $(BUILD)/tests/%.o $(TESTLIB_OBJ) $(STATIC)
	$(CC) -o $@ $< $(TESTLIB_OBJ) $(STATIC) $(LDFLAGS_ALL) $(LIBS)

# (a static pattern rule: the $(BUILD)/tests/% rule above must not take these)
$(FAULT_BIN): $(BUILD)/tests/fault/%: $(BUILD)/tests/fault/%.o $(FAULT_OBJ) $(TESTLIB_OBJ) $(STATIC)
	$(CC) -o $@ $< $(FAULT_OBJ) $(TESTLIB_OBJ) $(STATIC) $(LDFLAGS_ALL) $(FAULT_WRAP) $(LIBS)

$(BUILD)/tests/fuzz/replay_%: $(BUILD)/tests/fuzz/fuzz_%.o $(BUILD)/tests/fuzz/replay.o $(STATIC)
	$(CC) -o $@ $^ $(LDFLAGS_ALL) $(LIBS)

$(BUILD)/bench/%: $(BUILD)/bench/%.o $(STATIC)
	$(CC) -o $@ $< $(STATIC) $(LDFLAGS_ALL) $(LIBS)

$(PC): sdc.pc.in Makefile
	@mkdir -p $(dir $@)
	sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@VERSION@|$(VERSION)|g' sdc.pc.in > $@

# The test runner: every tests/test_* program prints "N passed, N failed" as its last line;
# tests/run.sh runs them (and the CLI tests) and prints the total.
test: $(TEST_BIN) $(REPLAY_BIN) $(FAULT_BIN) $(PROG) $(TEST_MPI)
	@SDC_BUILD=$(BUILD) sh tests/run.sh $(TEST_BIN) $(REPLAY_BIN) $(FAULT_BIN)

check:
	$(MAKE) config=release test
	$(MAKE) config=sanitize test

bench: $(BENCH_BIN) $(PROG)

# The Python package (python/, docs/python.md) built in place against this configuration's
# static library with Debian's python3 and numpy: import it with PYTHONPATH=$(BUILD)/python.
# (A sanitize build links ASan and loads only with libasan preloaded.)
PYTHON  ?= /usr/bin/python3
python: $(STATIC)
	cd python && SDC_LIB=$(abspath $(STATIC)) SDC_LDFLAGS="$(filter -fsanitize=%,$(OPT))" \
	  $(PYTHON) setup.py -q build --build-lib $(abspath $(BUILD))/python \
	  --build-temp $(abspath $(BUILD))/python-tmp

# libFuzzer (docs/fuzzing.md): the library built with clang into build/fuzz/ (whatever the
# config), each harness run FUZZ_SECONDS over a scratch copy of its seed corpus; fails on any
# crash, leak or timeout (the input is left in build/fuzz/artifacts/T/).
FUZZ_CC      ?= clang
FUZZ_SECONDS ?= 60
FUZZ_BUILD   := build/fuzz
FUZZ_CFLAGS  := -std=c11 -D_POSIX_C_SOURCE=200809L -fopenmp -Iinclude -Isrc $(WARN) -O1 -g \
                -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined \
                -fno-sanitize-recover=undefined -Wno-pass-failed -Wno-unused-function
FUZZ_LIB_OBJ := $(LIB_SRC:%.c=$(FUZZ_BUILD)/%.o) $(FUZZ_BUILD)/gen/builtin_models.o
FUZZ_BIN     := $(FUZZ_TARGETS:%=$(FUZZ_BUILD)/fuzz_%)

$(FUZZ_BUILD)/%.o: %.c
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -MMD -MP -c $< -o $@

$(FUZZ_BUILD)/host/bin2c: tools/embed/bin2c.c
	@mkdir -p $(dir $@)
	$(FUZZ_CC) -std=c11 -O2 $(WARN) -o $@ $<

$(FUZZ_BUILD)/gen/builtin_models.c: $(MODELS) $(FUZZ_BUILD)/host/bin2c Makefile
	@mkdir -p $(dir $@)
	$(FUZZ_BUILD)/host/bin2c $@ $(foreach f,$(MODELS),$(basename $(notdir $(f)))=$(f))

$(FUZZ_BUILD)/gen/builtin_models.o: $(FUZZ_BUILD)/gen/builtin_models.c
	$(FUZZ_CC) $(FUZZ_CFLAGS) -c $< -o $@

$(FUZZ_BUILD)/libsdc.a: $(FUZZ_LIB_OBJ)
	rm -f $@ && ar rcs $@ $^

$(FUZZ_BUILD)/fuzz_%: $(FUZZ_BUILD)/tests/fuzz/fuzz_%.o $(FUZZ_BUILD)/libsdc.a
	$(FUZZ_CC) -fsanitize=fuzzer,address,undefined -fopenmp -o $@ $^ -lm

fuzz: $(FUZZ_BIN)
	@sh tests/fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

install: all
	install -d $(DESTDIR)$(PREFIX)/include/sdc $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/bin
	install -m 644 include/sdc/*.h $(DESTDIR)$(PREFIX)/include/sdc/
	install -m 644 $(STATIC) $(DESTDIR)$(PREFIX)/lib/
	install -m 755 $(SHARED) $(DESTDIR)$(PREFIX)/lib/
	ln -sf libsdc.so.$(VERSION) $(DESTDIR)$(PREFIX)/lib/libsdc.so.0
	ln -sf libsdc.so.$(VERSION) $(DESTDIR)$(PREFIX)/lib/libsdc.so
	install -m 644 $(PC) $(DESTDIR)$(PREFIX)/lib/pkgconfig/sdc.pc
	install -m 755 $(PROG) $(DESTDIR)$(PREFIX)/bin/sdc

clean:
	rm -rf build

-include $(LIB_OBJ:.o=.d) $(TOOL_OBJ:.o=.d) $(TEST_BIN:=.d) $(BENCH_BIN:=.d) $(TESTLIB_OBJ:.o=.d)
-include $(FUZZ_SRC:%.c=$(BUILD)/%.d) $(BUILD)/tests/fuzz/replay.d $(FAULT_BIN:=.d) $(FAULT_OBJ:.o=.d)
-include $(FUZZ_LIB_OBJ:.o=.d) $(FUZZ_SRC:%.c=$(FUZZ_BUILD)/%.d)
