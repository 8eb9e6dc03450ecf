#!/usr/bin/env bash
# Installs everything hilstation's tests need, then runs them: generated-file checks, ruff, mypy, and every test
# (pytest --full, which builds and runs the C tests too). Safe to run again; reuses .venv. Arguments are passed
# to pytest: ./tools/test.sh -n 0 -x, ./tools/test.sh tests/fw.
set -euo pipefail
cd "$(dirname "$0")/.."

# apt_install WHY PACKAGE...: install with apt-get when root, else say what is missing and stop
apt_install() {
  local why=$1
  shift
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "tools/test.sh: installing $* ($why)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq ${APT_EXTRA:-} "$@" >/dev/null
  else
    echo "tools/test.sh: $why; install $* (or run as root to let this script do it)" >&2
    exit 1
  fi
}

need_apt=()
command -v gcc >/dev/null || need_apt+=(gcc libc6-dev)
command -v make >/dev/null || need_apt+=(make)
command -v arm-none-eabi-gcc >/dev/null || need_apt+=(gcc-arm-none-eabi libnewlib-arm-none-eabi)
if [ ${#need_apt[@]} -gt 0 ]; then
  apt_install "the C toolchains are missing" "${need_apt[@]}"
fi
# libFuzzer with ASan/UBSan on the C decoders and the firmware's receive path (tests/test_fuzz.py): clang and
# its runtime libraries (libclang-rt-dev holds libFuzzer's); a link of an empty target tells both are there
fuzz_probe='int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }'
if ! echo "$fuzz_probe" | clang -x c -fsanitize=fuzzer,address,undefined -o /dev/null - 2>/dev/null; then
  apt_install "clang with libFuzzer is missing" clang libclang-rt-dev
fi
# the firmware's ARM binary runs in the loop on QEMU's emulated Cortex-M3 (tests/fw/test_qemu_board.py);
# its recommends (GUI, EFI firmware, block drivers) are of no use to a headless Cortex-M3
if ! command -v qemu-system-arm >/dev/null; then
  APT_EXTRA=--no-install-recommends apt_install "QEMU (qemu-system-arm) is missing" qemu-system-arm
fi

# the report page is rendered in a real browser (tests/report/test_browser.py)
if ! command -v chromium >/dev/null && ! command -v chromium-browser >/dev/null; then
  apt_install "chromium (the report's browser test) is missing" chromium
fi

# the board history's tests start a real PostgreSQL server (initdb and pg_ctl in a temporary folder, a unix
# socket, no network: tests/history/conftest.py); Debian keeps them under /usr/lib/postgresql/<version>/bin
if ! command -v initdb >/dev/null && ! compgen -G "/usr/lib/postgresql/*/bin/initdb" >/dev/null; then
  apt_install "PostgreSQL's initdb and pg_ctl (the board history's tests) are missing" postgresql
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
# uv installs the same resolution as pip (pyproject.toml's bounds) from its cache, without unpacking every wheel
# again as pip does; pip brings uv itself. --compile-bytecode as pip does: where PYTHONDONTWRITEBYTECODE is set
# (here and in CI) nothing else writes the .pyc files, and every process the tests start would compile scipy again
.venv/bin/python -m pip install -q --upgrade pip uv
.venv/bin/uv pip install -q --compile-bytecode --python .venv/bin/python -e '.[dev]'
# and hilstation's own modules, which an editable install leaves as source: without this every CLI process the
# tests start compiled what it imports again (a tenth of a second or more each, some 600 processes a run)
.venv/bin/python -m compileall -q -j 0 hilstation tests >/dev/null

# Qt (pyqtgraph's binding, for the figures) needs a few system libraries even offscreen
if ! .venv/bin/python -c "import PySide6.QtGui" 2>/dev/null; then
  apt_install "Qt cannot load" libgl1 libegl1 libfontconfig1 libxkbcommon0 libglib2.0-0 libdbus-1-3 libx11-6
fi

.venv/bin/python firmware_proto/gen/protogen.py --check
.venv/bin/python firmware_proto/gen/make_vectors.py --check
.venv/bin/python firmware_proto/gen/make_filter_vectors.py --check
.venv/bin/ruff check .
.venv/bin/ruff format --check hilstation tests
# mypy (one core, some 15 s from a cold cache) beside the tests rather than before them: its report follows the
# tests', and either failing fails the run (stopped with the script if the tests are interrupted)
mypy_log=$(mktemp)
.venv/bin/mypy >"$mypy_log" 2>&1 &
mypy_pid=$!
trap 'kill "$mypy_pid" 2>/dev/null || true; rm -f "$mypy_log"' EXIT
# the full tier (every test, in parallel workers: pyproject.toml's addopts); more arguments go to pytest. The
# slowest listed, for keeping CI under 10 minutes
tests_rc=0
.venv/bin/python -m pytest --full --durations=15 "$@" || tests_rc=$?
mypy_rc=0
wait "$mypy_pid" || mypy_rc=$?
echo "mypy:"
cat "$mypy_log"
if [ "$mypy_rc" != 0 ]; then
  echo "tools/test.sh: mypy failed (above)" >&2
fi
exit $((tests_rc != 0 ? tests_rc : mypy_rc))
