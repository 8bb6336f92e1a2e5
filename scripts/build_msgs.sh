#!/usr/bin/env bash
# Build kroco_msgs from msg_defs/ with the real rosidl toolchain (ament_cmake +
# rosidl_generate_interfaces) and install it into the virtual environment's prefix.
set -euo pipefail
venv=$(cd "${1:-.venv}" && pwd)
top=$(cd "$(dirname "$0")/.." && pwd)
build=${KROCO_MSGS_BUILD_DIR:-$top/build/kroco_msgs}
mkdir -p "$build"
export AMENT_PREFIX_PATH=$venv CMAKE_PREFIX_PATH=$venv PATH=$venv/bin:$PATH
# cmake and ninja come pinned from PyPI into the venv (requirements-build.txt), so the
# build needs only a C/C++ compiler from the machine, whatever cmake it has or lacks.
cmake=$venv/bin/cmake
for tool in "$cmake" "$venv/bin/ninja"; do
  [ -x "$tool" ] || { echo "$tool is missing: run make setup (requirements-build.txt)"; exit 1; }
done
"$cmake" -S "$top/msg_defs" -B "$build" -G Ninja -DCMAKE_MAKE_PROGRAM="$venv/bin/ninja" \
  -DCMAKE_INSTALL_PREFIX="$venv" -DPython3_EXECUTABLE="$venv/bin/python" \
  -DBUILD_TESTING=OFF >"$build.log" 2>&1 || { tail -n 40 "$build.log"; exit 1; }
"$cmake" --build "$build" >>"$build.log" 2>&1 || { tail -n 40 "$build.log"; exit 1; }
"$cmake" --install "$build" >>"$build.log" 2>&1 || { tail -n 40 "$build.log"; exit 1; }
"$venv/bin/python" -c "import kroco_msgs.msg, kroco_msgs.srv" \
  || { echo "kroco_msgs was built but does not import"; exit 1; }
echo "kroco_msgs built and installed into $venv"
