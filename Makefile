# Every target bootstraps .venv when it is missing, so a fresh clone needs only `make demo` / `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench fixtures lint clean

# the compiled modules (setup.py) are rebuilt when their source changes
$(STAMP): pyproject.toml setup.py $(wildcard sdanc_ground/sdanc/*.py) sdanc_ground/plant/kernel.py \
		sdanc_ground/ground/smoother_kernel.py
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m sdanc_ground.demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

fixtures: $(STAMP)
	$(BIN)/python -m fixtures.regenerate

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) build *.egg-info out sdanc_ground/sdanc/*.so sdanc_ground/plant/*.so sdanc_ground/ground/*.so sdanc_ground/*__mypyc*.so
