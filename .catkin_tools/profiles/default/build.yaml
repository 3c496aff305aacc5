authors: []
blacklist: []
build_space: build
catkin_make_args: []
cmake_args:
- -DCMAKE_BUILD_TYPE=Release
- -DPYTHON_EXECUTABLE=/usr/bin/python3
- -DPython3_EXECUTABLE=/usr/bin/python3
- -DCATKIN_ENABLE_TESTING=ON
devel_layout: merged
devel_space: devel
extend_path: null
extends: null
install: false
install_space: install
isolate_install: false
jobs_args:
- -j2
licenses:
- BSD-3-Clause
log_space: logs
maintainers: []
make_args: []
source_space: src
use_env_cache: false
use_internal_make_jobserver: true
whitelist: []
