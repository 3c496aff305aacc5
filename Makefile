# groundfusion: the two commands of the README, and the rest.
#   make test   install Debian packages, build, check the Markdown links, run every gtest and rostest
#   make demo   the simulated TurtleBot2 mapping office_loop, headless, with its accuracy
#   make bench  benchmarks, results in bench/results/
#   make soak   the nodelet beside the simulator for 20,000 frames (bench/results/soak.md)
#   make docs   the images of README.md / docs/ from one run of the demo (scripts/make_docs.sh)
#   make build-gcc11  the whole workspace (gtests too) with g++-11 into build_gcc11/ devel_gcc11/
#               (scripts/build_gcc11.sh; not part of make test)
SHELL := /bin/bash

.PHONY: all deps build build-gcc11 test demo bench soak docs clean

all: build

deps:
	bash scripts/install_deps.sh

build: deps
	bash scripts/build.sh

build-gcc11: deps
	bash scripts/build_gcc11.sh

test:
	bash scripts/run_tests.sh

demo:
	bash scripts/demo.sh

bench: build
	bash bench/run_all.sh

soak: build
	bash bench/soak/run_soak.sh

docs:
	bash scripts/make_docs.sh

clean:
	rm -rf build devel logs install build_gcc11 devel_gcc11
