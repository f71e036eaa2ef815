# The commands README.md and docs/ name. Each one creates .venv and installs the kit when needed.
# A convenience only: docs/install.md gives every step as plain `python -m ...` commands (Windows).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
LAB_STAMP := $(VENV)/.installed-lab
STAMP  := $(VENV)/.installed

.PHONY: setup lab-setup reproduce test bench mutants lab wheelhouse clean

$(LAB_STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	@# The CPU build of torch where this machine has it (small, no CUDA); else pip's choice.
	$(BIN)/python -m pip install -q "torch==2.13.0" || echo "torch 2.13.0 not available here: pip will pick a torch>=2.2"
	$(BIN)/python -m pip install -q -e ".[lab]"
	touch $(LAB_STAMP)

$(STAMP): $(LAB_STAMP)
	$(BIN)/python -m pip install -q -e ".[lab,test,bench,ray]"
	touch $(STAMP)

lab-setup: $(LAB_STAMP)    ## create .venv and install the kit for a lab alone: no test, bench or ray extras (docs/install.md)

setup: $(STAMP)            ## create .venv and install the kit with its test, bench and ray extras

reproduce: $(STAMP)        ## the paper reproduction: train both rewards on Map-1, test on Map-2
	$(BIN)/explore-kit reproduce --out runs/reproduce --resume

test: $(STAMP)             ## unit tests and the notebooks in quick mode
	$(BIN)/python -m pytest -q

bench: $(STAMP)            ## speed benchmark, printed and written to results/bench.json (the committed one)
	$(BIN)/explore-kit bench --json results/bench.json

mutants: $(STAMP)          ## break the code that trained results/ one line at a time (Eq. 6, 7, 9, TD loss, fast nets, population, epsilon, sync, rewards); every break must fail a test
	$(BIN)/python scripts/mutants.py

lab: $(LAB_STAMP)          ## JupyterLab on the notebooks
	$(BIN)/jupyter lab notebooks/

.PHONY: student
student: $(STAMP)          ## the student edition of the notebooks (answers removed, checks kept) in runs/student/
	$(BIN)/python scripts/student_edition.py --out runs/student

.PHONY: book book-test
BOOK_STAMP := $(VENV)/.installed-book
$(BOOK_STAMP): $(STAMP)
	$(BIN)/python -m pip install -q -e ".[book]"
	touch $(BOOK_STAMP)

book: $(BOOK_STAMP)        ## the book: the notebooks run in full mode on results/ and the docs, as a static site in book/_build/html
	$(BIN)/python book/build.py

book-test: $(BOOK_STAMP)   ## the built book in headless Chromium (needs chromium): every page loads offline, no broken link or image, the viewer draws
	EXPLORE_KIT_BOOK_TEST=1 $(BIN)/python -m pytest -q tests/test_book.py

OUT ?= wheelhouse
wheelhouse: $(LAB_STAMP)   ## the wheels of a lab install for one platform, to install offline: make wheelhouse PLATFORM=win_amd64 OUT=DIR
	$(BIN)/explore-kit wheelhouse --out $(OUT) $(if $(PLATFORM),--platform $(PLATFORM))

clean:
	rm -rf $(VENV) runs
