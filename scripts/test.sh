#!/usr/bin/env bash
# Install everything the tests need (system packages for the firmware, a virtual
# environment with the package and its test extras) and run the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."

# Firmware toolchain: host gcc for `make -C firmware test`, avr-gcc + simavr for the AVR build.
need=()
for tool in gcc make avr-gcc simavr; do command -v "$tool" >/dev/null || need+=("$tool"); done
[ -f /usr/include/simavr/sim_avr.h ] || need+=(libsimavr-dev)
# clang with its runtime for -fsanitize=fuzzer (the firmware's libFuzzer harness).
command -v clang >/dev/null || need+=(clang)
compgen -G "/usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-*.a" >/dev/null || need+=(fuzzer)
if [ ${#need[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq gcc make gcc-avr avr-libc binutils-avr simavr libsimavr-dev \
    clang libclang-rt-14-dev >/dev/null
fi

# Debian's chromium for the 3-D page's tests (tests/page/, driven by Playwright; Playwright's
# own browser download is not used).
if ! command -v chromium >/dev/null; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends chromium fonts-liberation >/dev/null
fi

VENV="${VENV:-.venv}"
python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip
"$VENV/bin/python" -m pip install -q ".[test]"

export OPENBLAS_NUM_THREADS=1  # small matrices; immune to a busy second core
# The venv's tools (ruff, mperlc) on PATH: the generated code's format test must not skip.
export PATH="$(cd "$VENV/bin" && pwd):$PATH"
make -C firmware test  # unit tests under ASan/UBSan, and the AVR build's PING on simavr
# libFuzzer (ASan/UBSan) on the frame parser and node_handle, for a bounded time.
make -s -C firmware fuzz FUZZ_SECONDS="${FUZZ_SECONDS:-20}" 2>&1 | grep -E "^(Done|stat::)|ERROR|SUMMARY"
# The node firmware for a real robot: compile an example and build node 1 for the ATmega328P.
out="$(mktemp -d)"
"$VENV/bin/mperlc" examples/dual_scara.mperl -o "$out/build" >/dev/null
make -s -C firmware avr ROBOT_HEADER="$out/build/firmware/dual_scara_nodes.h" NODE=1
rm -rf "$out"
# Run from outside the checkout's package dir so the installed package (with its package
# data) is what the tests import.
# Two workers: the suite is CPU-bound and this machine has two cores. loadgroup: the tests
# of one robot outside the examples on one worker (tests/conftest.py), built once.
"$VENV/bin/python" -m pytest -q -n 2 --dist loadgroup "$@"
