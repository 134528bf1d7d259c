# frfid — one-command set-up: `make demo` and `make test` create .venv at the repo root and install frfid.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: install demo test lint docs sample-data validate bench fuzz mutate clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev,plot]'
	# pyFBS (MIT), a test oracle for the virtual-point transformation: without its dependencies, which pull in
	# PyQt5, VTK, pyvista, ansys-dpf, cvxpy and numba (hundreds of MB); its VPT needs only numpy, scipy, pandas
	$(BIN)/python -m pip install -q --no-deps 'pyfbs==1.0.7'
	# pyNastran (BSD-3), the export tests' BDF reader: without its declared numpy<2 (it reads decks under numpy 2.x;
	# pyproject.toml says why)
	$(BIN)/python -m pip install -q --no-deps 'pyNastran==1.4.1'
	touch $(STAMP)

# Byte-compile frfid as pip does for a regular install (an editable install under PYTHONDONTWRITEBYTECODE=1
# would recompile it at every command); stale .pyc files are ignored by Python, so this is only ever a speed-up.
install: $(STAMP)
	@$(BIN)/python -m compileall -q frfid

demo: install
	$(BIN)/frfid info sample_data/paper_conn.uff
	@echo
	@echo "# The paper's example: a steel tube on a 1000 lbf/in grounded spring, exact FRFs"
	$(BIN)/frfid identify sample_data/paper_conn.uff sample_data/paper_free.uff --units file --format table
	@echo
	@echo "# The same with the paper's +-10% magnitude noise on both states (its Fig. 6)"
	$(BIN)/frfid identify sample_data/paper_noisy_conn.uff sample_data/paper_noisy_free.uff --units file --format table
	@echo
	@echo "# Two bars joined by a spring-damper (k = 3e5 N/m, d = 60 N s/m), 2 free files"
	$(BIN)/frfid identify sample_data/joined_conn.uff sample_data/joined_free_a.uff sample_data/joined_free_b.uff --pair 11Z+:101Z+ --format table
	@echo
	@echo "# Two rubber mounts whose stiffness rises with frequency: third-octave bands"
	$(BIN)/frfid identify sample_data/mount_conn.uff sample_data/mount_free.uff --bands third-octave --format table
	@echo
	@echo "# The same with the fractional Zener model: k0, k_inf, tau, alpha"
	$(BIN)/frfid identify sample_data/mount_conn.uff sample_data/mount_free.uff --model fractional --format table
	@echo
	@echo "# A joint between two bars over Z and RY, with their coupling (file in in/lbf,"
	@echo "# rad, lbf.in): k_z = 1e5 N/m, k_theta = 2e3 N.m/rad, k_z,theta = 5e3 N/rad"
	$(BIN)/frfid identify sample_data/rotjoint_conn.uff sample_data/rotjoint_free_a.uff sample_data/rotjoint_free_b.uff --joint 21:101 --joint-matrix full --format table
	@echo
	@echo "# A 6-DOF bushing between two frames, measured as labs do: 3 tri-axial sensors and 9 impacts around"
	@echo "# each interface block, no rotation measured; virtual points from the channels' geometry"
	@echo "# (truth: k_x, k_y, k_z = 200, 300, 500 kN/m; k_rx, k_ry, k_rz = 300, 400, 250 N.m/rad; k_x,ry = 2 kN/rad)"
	$(BIN)/frfid info sample_data/bushing_free_a.uff --geometry sample_data/bushing_channels.csv
	$(BIN)/frfid identify sample_data/bushing_conn.uff sample_data/bushing_free_a.uff sample_data/bushing_free_b.uff --geometry sample_data/bushing_channels.csv --joint 100:200 --joint-matrix full --format table

test: install
	$(BIN)/python -m pytest -q -n 2

lint: install
	$(BIN)/ruff check frfid tests scripts bench fuzz

sample-data: install
	$(BIN)/python scripts/make_sample_data.py sample_data
	$(BIN)/python scripts/make_vpt_sample.py sample_data
	$(BIN)/python scripts/make_trend_sample.py sample_data

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis fuzz/findings mutants site

# The documentation site (docs/ plus an API reference generated from the docstrings) in site/; mkdocs.yml sets
# strict mode: a broken link, a missing anchor or a docstring mkdocstrings cannot read fails the build.
docs: install
	$(BIN)/mkdocs build --quiet

bench: install
	$(BIN)/python bench/run.py $(BENCH)

FUZZ_SECONDS ?= 60
# Fuzz the readers for FUZZ_SECONDS (half UFF in process, half HDF5/MATLAB byte flips in subprocesses), then
# manifests, check files and output paths for FUZZ_SECONDS (fuzz/fuzz_texts.py, a third each);
# atheris is installed into .venv on demand; without it the UFF half is a plain random-mutation loop.
fuzz: install
	$(BIN)/python -c "import atheris" 2>/dev/null || $(BIN)/python -m pip install -q atheris \
		|| echo "atheris could not be installed: using the random-mutation loop"
	$(BIN)/python fuzz/fuzz_readers.py --seconds $(FUZZ_SECONDS)
	$(BIN)/python fuzz/fuzz_texts.py --seconds $(FUZZ_SECONDS)

MUTATE_SAMPLE ?= 100
MUTATE_SEED ?= 1
# Mutation testing (docs/testing.md): a seeded sample of MUTATE_SAMPLE mutants of frfid/engine, the HDF5 guard and
# the escaping of text from files, stratified by file, each against the tests that call the mutated function;
# kill rate with its 95 % interval and the surviving mutants in mutants/report.md
mutate: install
	MUTATE_SAMPLE=$(MUTATE_SAMPLE) MUTATE_SEED=$(MUTATE_SEED) nice -n 10 $(BIN)/python scripts/mutate.py

# The slow tests (asserted floors and coverage ranges), then every published number of README.md and docs/
# recomputed and compared with the text (scripts/validate.py --check: exit 1 names each number that moved).
validate: install
	$(BIN)/python -m pytest -q -n 2 -m slow
	$(BIN)/python scripts/validate.py --check --jobs 2 --figures docs/figures
