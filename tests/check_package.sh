#!/usr/bin/env bash
# The Debian packages as a user meets them: CPack builds libvebs1, libvebs-dev, vebs and python3-vebs
# (prefix /usr) in a tree of its own; lintian finds no error in them; they are unpacked into an empty
# root (dpkg-deb -x), and from there a C consumer builds with pkg-config and runs, the Python package
# imports and loads the unpacked libvebs.so.1 (no VEBS_LIBRARY), and `vebs view` finds its viewer.
set -euo pipefail
src=$1 build=$2
for tool in dpkg-deb dpkg-shlibdeps lintian; do
  command -v $tool > /dev/null || { echo "check_package needs $tool (.ci/setup installs dpkg-dev and lintian)"; exit 1; }
done
work=$build/check_package
rm -rf "$work"; mkdir -p "$work/root"
cmake -S "$src" -B "$work/build" -DCMAKE_INSTALL_PREFIX=/usr -DVEBS_BUILD_TESTS=OFF -DVEBS_BUILD_BENCH=OFF \
      -DVEBS_DATA_DIR= > "$work/configure.log"
cmake --build "$work/build" -j2 > "$work/build.log"
# The viewer's three.js files, staged from npm as for the glTF checks.
bash "$src/tests/gltf/setup.sh" "$src" "$build"
cp -r "$build/viewer" "$work/build/viewer"
(cd "$work/build" && cpack -G DEB > "$work/cpack.log")
debs=("$work"/build/*.deb)
names=$(for d in "${debs[@]}"; do dpkg-deb -f "$d" Package; done | sort | tr '\n' ' ')
[ "$names" = "libvebs-dev libvebs1 python3-vebs vebs " ] || { echo "cpack made: $names"; exit 1; }
lintian --tag-display-limit 0 "${debs[@]}" > "$work/lintian.log" 2>&1 || true
if grep -q '^E: ' "$work/lintian.log"; then
  echo "lintian found errors:"; grep '^E: ' "$work/lintian.log"; exit 1
fi
echo "lintian: $(grep -c '^W: ' "$work/lintian.log" || true) warnings, no errors"
grep -q libcholmod <<< "$(dpkg-deb -f "$work"/build/libvebs1_*.deb Depends)" || { echo "libvebs1 does not depend on CHOLMOD"; exit 1; }
grep -q 'libvebs1 (= ' <<< "$(dpkg-deb -f "$work"/build/vebs_*.deb Depends)" || { echo "vebs does not depend on libvebs1"; exit 1; }
grep -q 'libjansson4' <<< "$(dpkg-deb -f "$work"/build/vebs_*.deb Depends)" || { echo "vebs (its reports) does not depend on libjansson4"; exit 1; }
grep -q 'python3-numpy' <<< "$(dpkg-deb -f "$work"/build/python3-vebs_*.deb Depends)" || { echo "python3-vebs lacks python3-numpy"; exit 1; }
for d in "${debs[@]}"; do dpkg-deb -x "$d" "$work/root"; done
root=$work/root
libdir=$(dirname "$(find "$root/usr/lib" -name 'libvebs.so.1' | head -n 1)")
cat > "$work/consumer.c" <<'C'
#include <stdio.h>
#include <vebs/vebs.h>
int main(void)
{
    if (vebs_version_number() != VEBS_VERSION_NUMBER) return 1;
    printf("consumer: libvebs %d\n", (int)vebs_version_number());
    return 0;
}
C
export PKG_CONFIG_PATH=$libdir/pkgconfig
[ "$(pkg-config --variable=includedir vebs)" -ef "$root/usr/include" ] || { echo "vebs.pc does not point into the root"; exit 1; }
cc "$work/consumer.c" $(pkg-config --cflags --libs vebs) -o "$work/consumer"
LD_LIBRARY_PATH=$libdir "$work/consumer"
ldd_out=$(LD_LIBRARY_PATH=$libdir ldd "$work/consumer" | grep libvebs)
case "$ldd_out" in *"$root"*) ;; *) echo "the consumer loads another libvebs: $ldd_out"; exit 1 ;; esac
loaded=$(env -u VEBS_LIBRARY PYTHONPATH="$root/usr/lib/python3/dist-packages" /usr/bin/python3 -c \
  'import vebs, vebs._native as n; print(vebs.__file__, n.lib._name, vebs.version())')
echo "python: $loaded"
case "$loaded" in "$root/usr/lib/python3/dist-packages/vebs/__init__.py $libdir/libvebs.so.1 "*) ;;
  *) echo "the unpacked Python package did not load the unpacked library"; exit 1 ;; esac
printf 'glTF' > "$work/shape.glb"
LD_LIBRARY_PATH=$libdir env -u VEBS_VIEWER_DIR "$root/usr/bin/vebs" view "$work/shape.glb" --out "$work/view" > "$work/view.log"
[ -f "$work/view/index.html" ] && [ -f "$work/view/three/build/three.module.js" ] ||
  { echo "vebs view did not find the packaged viewer"; cat "$work/view.log"; exit 1; }
echo "packages: $names built, lint-free of errors, and work from an unpacked root (C, Python, viewer)"
