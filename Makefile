# flange — block-diagram simulator for electro-mechanical systems.
# `make` builds build/flange; `make test`, `make demo`, `make bench`, `make deps`.
# The object groups below are the architecture: engine, blocks, render, CLI.

CC      ?= gcc
OPT     ?= -O2 -g
WARN     = -Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wno-unused-parameter
# Link-time optimisation for the program: the blocks reach their inputs,
# outputs and parameters through small accessors in another file, called at
# every evaluation (17% of a switched run).  Fat objects: the tests link the
# same objects without it.
LTO     ?= $(if $(findstring clang,$(CC)),,-flto=auto -ffat-lto-objects)
CFLAGS  += -std=c11 -D_GNU_SOURCE $(OPT) $(WARN) -Isrc -Iblocks -Irender $(SAN) $(LTO)
LDFLAGS += $(SAN)
B        = build

# Debian 12 packages the build and the tests need (`make deps` installs them).
DEB_PKGS = gcc make pkg-config libjansson-dev libsundials-dev liblapacke-dev liblapack-dev libblas-dev libgfortran-12-dev \
           libosmesa6-dev libpng-dev libfreetype-dev libfftw3-dev fonts-dejavu-core

ENGINE_O = $(B)/src/diag.o $(B)/src/names.o $(B)/src/expr.o $(B)/src/expr_fn.o $(B)/src/expr_prog.o $(B)/src/dgm_read.o \
           $(B)/src/dgm_edit.o $(B)/src/compile.o $(B)/src/sched.o $(B)/src/blkctx.o \
           $(B)/src/netla.o $(B)/src/netla_util.o $(B)/src/net.o $(B)/src/net_topo.o \
           $(B)/src/sim.o $(B)/src/record.o $(B)/src/integ.o $(B)/src/stiff.o $(B)/src/trace.o $(B)/src/holds.o \
           $(B)/src/measure.o $(B)/src/meas_fit.o $(B)/src/output.o $(B)/src/report.o $(B)/src/fileset.o \
           $(B)/src/sweep.o $(B)/src/sweep_case.o \
           $(B)/src/sweep_meas.o $(B)/src/sweep_out.o $(B)/src/sweep_mpi.o
BLOCKS_O = $(B)/blocks/registry.o $(B)/blocks/signal.o $(B)/blocks/discrete.o \
           $(B)/blocks/sources.o $(B)/blocks/fromfile.o $(B)/blocks/rotational.o $(B)/blocks/translational.o \
           $(B)/blocks/electrical.o $(B)/blocks/sensors.o \
           $(B)/blocks/control.o $(B)/blocks/nonlinear.o $(B)/blocks/routing.o \
           $(B)/blocks/power.o $(B)/blocks/machines.o $(B)/blocks/pmsm.o
RENDER_O = $(B)/render/glctx_osmesa.o $(B)/render/plot_gl.o $(B)/render/text.o \
           $(B)/render/png.o $(B)/render/heat.o
CLI_O    = $(B)/src/main.o

# Linked statically (the -dev packages ship the archives): a run is short,
# and loading fifteen shared libraries would cost more than simulating.
ENGINE_LIBS = -Wl,-Bstatic -ljansson -lsundials_arkode -lsundials_cvode -lsundials_nvecserial \
              -lsundials_sunlinsoldense -lsundials_sunmatrixdense -llapacke -llapack -lblas -lfftw3 \
              -lgfortran -lquadmath -Wl,-Bdynamic -lm -ldl
RENDER_LIBS = -lOSMesa -lpng -lfreetype -lm
RENDER_CFLAGS = -fPIC $(shell pkg-config --cflags freetype2 2>/dev/null)

UNIT_TESTS = $(patsubst tests/unit/%.c,$(B)/tests/%,$(wildcard tests/unit/test_*.c))

# `make mpi`: build/flange-mpi, flange with sweeps over MPI (Open MPI's
# mpicc; the default build needs no MPI).  `make test` builds it too when
# mpicc is there, and tests/cli_sweep.sh runs it under mpirun.
MPICC   ?= mpicc
MPI_DEB  = libopenmpi-dev openmpi-bin
MPI_BIN  = $(if $(shell command -v $(MPICC) 2>/dev/null),$(B)/flange-mpi)

# `make install PREFIX=/usr/local DESTDIR=...`: the program, its renderer in
# PREFIX/lib/flange (found there relative to PREFIX/bin/flange), a copy of
# the font the pictures use (with its licence), the man page flange(1) made
# from the --help texts, and bash completion.  `make uninstall` removes them.
PREFIX  ?= /usr/local
BINDIR   = $(PREFIX)/bin
LIBDIR   = $(PREFIX)/lib/flange
DATADIR  = $(PREFIX)/share/flange
MANDIR   = $(PREFIX)/share/man/man1
COMPDIR  = $(PREFIX)/share/bash-completion/completions
FONT     = /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
FONT_LICENCE = /usr/share/doc/fonts-dejavu-core/copyright

.PHONY: all test unit demo bench deps clean san mpi install uninstall man
all: $(B)/flange $(B)/libflange-render.so

# Not position-independent: the static libraries would cost thousands of
# relocations at every start.
$(B)/flange: $(CLI_O) $(ENGINE_O) $(BLOCKS_O)
	$(CC) $(LDFLAGS) $(if $(LTO),-flto=auto) -no-pie -static-libgcc -o $@ $^ $(ENGINE_LIBS)

$(B)/flange-mpi: $(CLI_O) $(filter-out $(B)/src/sweep_mpi.o,$(ENGINE_O)) $(B)/mpi/sweep_mpi.o $(BLOCKS_O)
	OMPI_CC=$(CC) $(MPICC) $(LDFLAGS) $(if $(LTO),-flto=auto) -no-pie -static-libgcc -o $@ $^ $(ENGINE_LIBS)

$(B)/mpi/sweep_mpi.o: src/sweep_mpi.c $(wildcard src/*.h blocks/block.h)
	@mkdir -p $(dir $@)
	OMPI_CC=$(CC) $(MPICC) $(CFLAGS) -DFLANGE_MPI -c -o $@ $<

mpi:
	@sh tests/deps.sh $(MPI_DEB)
	@$(MAKE) --no-print-directory $(B)/flange-mpi $(B)/libflange-render.so

$(B)/libflange-render.so: $(RENDER_O)
	$(CC) $(LDFLAGS) -shared -o $@ $^ $(RENDER_LIBS)

$(B)/src/%.o: src/%.c $(wildcard src/*.h blocks/block.h render/render.h)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c -o $@ $<
$(B)/blocks/%.o: blocks/%.c $(wildcard src/*.h blocks/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c -o $@ $<
$(B)/render/%.o: render/%.c $(wildcard render/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(RENDER_CFLAGS) -c -o $@ $<

# Unit tests link the engine and blocks (not the CLI); test_render and
# test_sweep also the renderer.
$(B)/tests/test_sweep: tests/unit/test_sweep.c $(ENGINE_O) $(BLOCKS_O) $(RENDER_O) tests/unit/minitest.h
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(RENDER_CFLAGS) -Itests/unit -o $@ $< $(ENGINE_O) $(BLOCKS_O) $(RENDER_O) $(ENGINE_LIBS) $(RENDER_LIBS)
$(B)/tests/test_render: tests/unit/test_render.c $(ENGINE_O) $(BLOCKS_O) $(RENDER_O) tests/unit/minitest.h
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(RENDER_CFLAGS) -Itests/unit -o $@ $< $(ENGINE_O) $(BLOCKS_O) $(RENDER_O) $(ENGINE_LIBS) $(RENDER_LIBS)
# The failure-injection test wraps the allocator and the engine's phases at
# link time (tests/unit/test_alloc_fail.c).
FAILINJ_WRAP = malloc calloc realloc free strdup strndup posix_memalign open_memstream \
               net_compile net_start sim_run strbuffer_append_byte
$(B)/tests/test_alloc_fail: tests/unit/test_alloc_fail.c $(ENGINE_O) $(BLOCKS_O) tests/unit/minitest.h
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -Itests/unit -no-pie -o $@ $< $(ENGINE_O) $(BLOCKS_O) $(ENGINE_LIBS) \
	    $(foreach w,$(FAILINJ_WRAP),-Wl,--wrap=$(w))
$(B)/tests/%: tests/unit/%.c $(ENGINE_O) $(BLOCKS_O) tests/unit/minitest.h
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -Itests/unit -o $@ $< $(ENGINE_O) $(BLOCKS_O) $(ENGINE_LIBS)

$(B)/bench_run: tests/bench_run.c
	$(CC) $(CFLAGS) -o $@ $<

$(B)/bench_render: tests/bench_render.c $(RENDER_O) $(ENGINE_O) $(BLOCKS_O)
	$(CC) $(CFLAGS) -o $@ $^ $(ENGINE_LIBS) $(RENDER_LIBS)

deps:
	@sh tests/deps.sh $(DEB_PKGS)

unit: all $(UNIT_TESTS)
	@sh tests/run_all.sh --unit $(UNIT_TESTS)

test: deps
	@$(MAKE) --no-print-directory all $(UNIT_TESTS) $(MPI_BIN)
	@FLANGE=$(B)/flange FLANGE_MPI=$(B)/flange-mpi sh tests/run_all.sh $(UNIT_TESTS)

demo: deps
	@$(MAKE) --no-print-directory all
	@sh tests/demo.sh

bench: deps
	@$(MAKE) --no-print-directory all $(B)/bench_run $(B)/bench_render $(MPI_BIN)
	@sh tests/bench.sh

man: $(B)/flange.1
$(B)/flange.1: $(B)/flange dist/mkman.sh
	sh dist/mkman.sh $(B)/flange > $@.tmp && mv $@.tmp $@

install: all $(B)/flange.1
	@test -r $(FONT) || { echo "install: $(FONT) is missing: \`make deps\` installs fonts-dejavu-core" >&2; exit 1; }
	install -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(LIBDIR) $(DESTDIR)$(DATADIR) $(DESTDIR)$(MANDIR) $(DESTDIR)$(COMPDIR)
	install -m 755 $(B)/flange $(DESTDIR)$(BINDIR)/flange
	install -m 644 $(B)/libflange-render.so $(DESTDIR)$(LIBDIR)/libflange-render.so
	install -m 644 $(FONT) $(DESTDIR)$(DATADIR)/DejaVuSans.ttf
	install -m 644 $(FONT_LICENCE) $(DESTDIR)$(DATADIR)/DejaVuSans.copyright
	install -m 644 $(B)/flange.1 $(DESTDIR)$(MANDIR)/flange.1
	install -m 644 dist/flange.bash $(DESTDIR)$(COMPDIR)/flange

uninstall:
	rm -f $(DESTDIR)$(BINDIR)/flange $(DESTDIR)$(LIBDIR)/libflange-render.so \
	      $(DESTDIR)$(DATADIR)/DejaVuSans.ttf $(DESTDIR)$(DATADIR)/DejaVuSans.copyright \
	      $(DESTDIR)$(MANDIR)/flange.1 $(DESTDIR)$(COMPDIR)/flange
	rmdir $(DESTDIR)$(LIBDIR) $(DESTDIR)$(DATADIR) 2>/dev/null || true

# Sanitizer run of the whole suite in a separate build tree.  Mesa's own
# allocations that live until exit are not ours: tests/lsan.supp.
san:
	ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp \
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	$(MAKE) B=build-san SAN="-fsanitize=address,undefined -fno-omit-frame-pointer" OPT="-O1 -g" LTO= test

clean:
	rm -rf $(B) build-san
