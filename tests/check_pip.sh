#!/usr/bin/env bash
# python/pyproject.toml as a user without a package index meets it: in a virtual environment made with
# --system-site-packages (NumPy from Debian), `pip install --no-build-isolation ./python` installs the
# package with Debian's setuptools, and it imports from the environment and calls the library
# (VEBS_LIBRARY, set by ctest, names the built one).
set -euo pipefail
src=$1 build=$2
work=$build/check_pip
rm -rf "$work"; mkdir -p "$work"
/usr/bin/python3 -c 'import venv, setuptools, pip' 2> /dev/null ||
  { echo "check_pip needs python3-venv, python3-setuptools and python3-pip (.ci/setup installs them)"; exit 1; }
cp -r "$src/python" "$work/python"  # pip builds in place: keep the source tree clean
rm -rf "$work/python/tests" "$work/python/vebs/__pycache__"
/usr/bin/python3 -m venv --system-site-packages "$work/venv"
"$work/venv/bin/pip" install --no-build-isolation --no-index --no-deps -q "$work/python" > "$work/pip.log" 2>&1 ||
  { cat "$work/pip.log"; exit 1; }
got=$(cd "$work" && "$work/venv/bin/python" -c 'import vebs; print(vebs.__file__); print(vebs.version())')
case "$got" in "$work/venv/lib/python3"*"/site-packages/vebs/__init__.py"*) ;;
  *) echo "the package imported from elsewhere: $got"; exit 1 ;; esac
shown=$("$work/venv/bin/pip" show vebs)  # whole, not piped into grep -q (pip fails on a closed pipe)
grep -qx 'Version: 1.0.0' <<< "$shown" || { echo "pip does not know vebs 1.0.0: $shown"; exit 1; }
echo "pip installed vebs into a venv: $(echo "$got" | tr '\n' ' ')"
