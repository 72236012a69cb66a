#!/usr/bin/env bash
# Installs into a scratch prefix and builds a tiny consumer against it both ways: pkg-config (shared
# and static) and find_package(vebs) (vebs::vebs and vebs::vebs_static); runs each. The installed
# Python package loads the installed library with no VEBS_LIBRARY, and the installed `vebs view`
# finds the installed viewer.
set -euo pipefail
src=$1 build=$2
work=$build/check_install
rm -rf "$work"; mkdir -p "$work/consumer"
# The viewer's three.js files come from npm (tests/gltf/setup.sh, as for the glTF checks): staged first,
# so that the install takes them whatever the order the checks run in.
viewer=0
if command -v npm > /dev/null; then bash "$src/tests/gltf/setup.sh" "$src" "$build"; viewer=1; fi
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
cat > "$work/consumer/main.c" <<'C'
#include <stdio.h>
#include <vebs/vebs.h>
int main(void)
{
    const float p[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t t[3] = {0, 1, 2};
    vebs_mesh *mesh = NULL;
    int64_t n = 0;
    if (vebs_version_number() != VEBS_VERSION_NUMBER) return 1;
    if (vebs_mesh_create(NULL, p, 3, 12, VEBS_TYPE_FLOAT32, t, 1, 12, &mesh) != VEBS_OK) return 2;
    if (vebs_mesh_get_i64(mesh, VEBS_MESH_EDGE_COUNT, &n) != VEBS_OK || n != 3) return 3;
    vebs_mesh_destroy(mesh);
    puts("consumer ok");
    return 0;
}
C
export PKG_CONFIG_PATH=$work/prefix/lib/pkgconfig:$work/prefix/lib/x86_64-linux-gnu/pkgconfig
libdir=$(pkg-config --variable=libdir vebs)
cc "$work/consumer/main.c" $(pkg-config --cflags --libs vebs) -Wl,-rpath,"$libdir" -o "$work/pc_shared"
"$work/pc_shared"
cc "$work/consumer/main.c" $(pkg-config --cflags vebs) "$libdir/libvebs.a" $(pkg-config --libs-only-l --static vebs | sed 's/-lvebs//') -o "$work/pc_static"
"$work/pc_static"
cat > "$work/consumer/CMakeLists.txt" <<'CM'
cmake_minimum_required(VERSION 3.16)
project(consumer C)
find_package(vebs 1 REQUIRED)
add_executable(shared_consumer main.c)
target_link_libraries(shared_consumer PRIVATE vebs::vebs)
add_executable(static_consumer main.c)
target_link_libraries(static_consumer PRIVATE vebs::vebs_static)
CM
cmake -S "$work/consumer" -B "$work/consumer/build" -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/consumer.log"
cmake --build "$work/consumer/build" >> "$work/consumer.log"
"$work/consumer/build/shared_consumer"
"$work/consumer/build/static_consumer"
ldd "$work/consumer/build/static_consumer" | grep -q libvebs && { echo "static consumer links libvebs.so"; exit 1; }
libdir=$(dirname "$(find "$work/prefix" -name libvebs.so.1 | head -n 1)")
loaded=$(cd "$work" && env -u VEBS_LIBRARY PYTHONPATH="$work/prefix/lib/python3/dist-packages" /usr/bin/python3 -c \
  'import vebs, vebs._native as n; print(vebs.__file__, n.lib._name)')
[ "$loaded" = "$work/prefix/lib/python3/dist-packages/vebs/__init__.py $libdir/libvebs.so.1" ] ||
  { echo "the installed Python package loaded: $loaded"; exit 1; }
[ -f "$work/prefix/share/vebs/viewer/index.html" ] || { echo "the viewer was not installed"; exit 1; }
if [ $viewer = 1 ]; then
  printf 'glTF' > "$work/shape.glb"
  LD_LIBRARY_PATH=$libdir env -u VEBS_VIEWER_DIR "$work/prefix/bin/vebs" view "$work/shape.glb" --out "$work/view" > "$work/view.log"
  [ -f "$work/view/three/build/three.module.js" ] || { echo "the installed vebs view did not find its viewer"; exit 1; }
fi
echo "installed tree works through pkg-config and find_package, shared and static; Python and the viewer from the prefix"
