#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds with warnings as errors, runs every test
# on lavapipe with the validation layer.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DBNR_WARNINGS_AS_ERRORS=ON
cmake --build build
ctest --test-dir build --output-on-failure -j2

# The Python package as a user installs it (docs/python.md): pip install ./python into a fresh venv
# (pip fetches scikit-build-core, pybind11 and numpy), then the same tests on that copy.
# The venv is made from the interpreter the build chose (cmake/BnrPickPython.cmake).
python_exe=$(sed -n 's/^Python_EXECUTABLE:[A-Z]*=//p' build/CMakeCache.txt)
rm -rf build/venv
"${python_exe:-python3}" -m venv build/venv
build/venv/bin/pip install --quiet --disable-pip-version-check ./python pytest
(cd build && VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json BNR_CLI="$PWD/examples/cli/bnr" \
   venv/bin/python -m pytest -q -p no:cacheprovider ../python/tests)

# The fuzz targets (tests/fuzz, docs/reliability.md): clang + libFuzzer with ASan and UBSan, their
# saved findings replayed and 20,000 executions each from the seed corpus.
bash scripts/fuzz.sh 20000
