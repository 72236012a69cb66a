#!/usr/bin/env bash
# The Python package's ctypes prototypes and pinned numbers agree with vebs.h (read from the
# sources: tests/check_python_api.py says what is compared).
set -euo pipefail
src=$1
exec python3 "$src/tests/check_python_api.py" "$src"
