# groundfusion: the two commands of the README, and the rest.
#   make test   install Debian packages, build, run every gtest and rostest
#   make bench  benchmarks, results in bench/results/
SHELL := /bin/bash

.PHONY: all deps build test bench clean

all: build

deps:
	bash scripts/install_deps.sh

build: deps
	bash scripts/build.sh

test:
	bash scripts/run_tests.sh

bench: build
	bash bench/run_all.sh

clean:
	rm -rf build devel logs install
