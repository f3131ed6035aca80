#!/usr/bin/env bash
# Build the generated ROS 2 interface packages in interfaces/ (tf2_msgs, hri_msgs) against the
# project's venv, for machines where they are not installed (ROS 2 from PyPI wheels). Called by
# `./dev setup`.
#
#   scripts/build_interfaces.sh          build if needed (a no-op run takes well under a second)
#   scripts/build_interfaces.sh --force  rebuild even when nothing changed
#
# Environment: VENV (default <repo>/.venv). Needs cmake, make and a C++ compiler (Debian's) and
# the wheels of requirements-interfaces.txt in the venv; `./dev setup` installs all of them.
#
# What it does, per package of PACKAGES:
# - If a package of that name that this script did not build imports with the venv's Python (a
#   real ROS install, e.g. a sourced /opt/ros/<distro> with tf2_msgs or hri_msgs), it is not
#   built. When no package is left to build, the script removes its own hooks and stops.
# - Otherwise it configures, builds (2 jobs) and installs the packages into the prefix
#   $VENV/interfaces, a private prefix inside the venv, so they live and die with the venv and
#   pip never sees them.
# - How the result is found at run time, with nothing sourced and no variables to set:
#   * Python: the file <site-packages>/motion_graph_interfaces.pth puts
#     $VENV/interfaces/lib/python3.X/site-packages on sys.path (after site-packages itself, so a
#     pip-installed package of the same name would win).
#   * Shared libraries: the PyPI ROS wheels ship `ros-wheels-bootstrapper`, whose .pth re-executes
#     the interpreter once with LD_LIBRARY_PATH = <venv>/lib plus every <site-packages>/ros_*.libs
#     directory. The symlink <site-packages>/ros_motion_graph_interfaces.libs ->
#     $VENV/interfaces/lib joins that mechanism. (LD_LIBRARY_PATH is needed, not only an RPATH:
#     rosidl_typesupport_c finds the per-middleware type support libraries by searching it.)
#   * Processes that were started already bootstrapped before the first build (their
#     LD_LIBRARY_PATH lacks the new directory) must be restarted.
# - Each built package is verified in a fresh process: it imports from the prefix, its C type
#   support loads, and its type hashes are the ones real ROS 2 systems use (EXPECTED below), so
#   it interoperates with the real package on the wire.
# - The stamp $VENV/interfaces/.build-stamp holds a hash of the inputs (package sources, this
#   script, the pinned wheel lists, the packages to build); a run with an unchanged stamp and
#   working hooks does nothing.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
PY="$VENV/bin/python"
PREFIX="$VENV/interfaces"
BUILD_ROOT="$ROOT/build/interfaces"
STAMP="$PREFIX/.build-stamp"
PTH_NAME="motion_graph_interfaces.pth"
LIBS_NAME="ros_motion_graph_interfaces.libs"
PACKAGES=(tf2_msgs hri_msgs)
# The message each package's probe imports, and the type hashes real ROS 2 systems use:
# tf2_msgs/TFMessage's as Jazzy/Kilted report it; hri_msgs's (ROS4HRI 2.x, the same field names
# and types) as REP-2011 computes them, checked independently by test/test_hri_msgs_interface.py.
declare -A PROBE_MSG=([tf2_msgs]=TFMessage [hri_msgs]=IdsList)
declare -A EXPECTED=(
  [tf2_msgs]="tf2_msgs/msg/TFMessage=RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
  [hri_msgs]="hri_msgs/msg/IdsList=RIHS01_7e0812d1ac945c98fd3e393568d581ad0ab567f37b24eff633eab778c1bfe62d hri_msgs/msg/EngagementLevel=RIHS01_275391f46d2e6cc0d21085f8e02dce6a8150baa57539ec99bd9f4e0321443788"
)
FORCE=0
case "${1:-}" in
  --force) FORCE=1 ;;
  "") ;;
  *) echo "usage: $0 [--force]" >&2; exit 2 ;;
esac

log() { printf '\033[1m[interfaces]\033[0m %s\n' "$*" >&2; }
die() { log "error: $*"; exit 1; }

[[ -x "$PY" ]] || die "no venv at $VENV (run ./dev setup)"
# One run at a time: parallel ./dev runs share the venv.
exec 9>"$VENV/.interfaces.lock"
flock 9

# One interpreter start: site-packages directory, Python version, and for each package the file
# of the one that imports ("-" when none does). The bootstrap guard is dropped so the probe sees
# the library path that a fresh process gets.
probe() {
  local specs=()
  for pkg in "${PACKAGES[@]}"; do specs+=("$pkg:${PROBE_MSG[$pkg]}"); done
  env -u _ROS_WHEELS_BOOTSTRAP_COMPLETE "$PY" - "${specs[@]}" <<'EOF'
import importlib
import sys
import sysconfig

print(sysconfig.get_path("purelib"))
print(f"{sys.version_info.major}.{sys.version_info.minor}")
for spec in sys.argv[1:]:
    pkg, msg = spec.split(":")
    try:
        mod = importlib.import_module(pkg)
        getattr(importlib.import_module(pkg + ".msg"), msg)
    except (ImportError, AttributeError):
        print("-")
    else:
        print(mod.__file__ or "-")
EOF
}
PROBE="$(probe)" || die "$PY does not run"
declare -A ORIGIN
{
  read -r SITE
  read -r PYVER
  for pkg in "${PACKAGES[@]}"; do read -r "ORIGIN[$pkg]"; done
} <<<"$PROBE"
PREFIX_SITE="$PREFIX/lib/python$PYVER/site-packages"

remove_hooks() { rm -f "$SITE/$PTH_NAME" "$SITE/$LIBS_NAME"; }

# 1. Packages from elsewhere (a real ROS install): use them, build the others only.
NEED=()
for pkg in "${PACKAGES[@]}"; do
  origin="${ORIGIN[$pkg]}"
  if [[ "$origin" != "-" && "$origin" != "$PREFIX"/* ]]; then
    log "$pkg found at ${origin%/__init__.py}: not building it"
  else
    NEED+=("$pkg")
  fi
done
if ((${#NEED[@]} == 0)); then
  if [[ -e "$SITE/$PTH_NAME" || -L "$SITE/$LIBS_NAME" ]]; then
    log "every interface package is installed; removing the generated ones' hooks"
    remove_hooks
  fi
  exit 0
fi

# 2. Nothing changed since the last successful build: done (or only the hooks to restore).
inputs_hash() {
  {
    (cd "$ROOT" && find interfaces -type f -print0 | LC_ALL=C sort -z | xargs -0 sha256sum)
    sha256sum "$ROOT/scripts/build_interfaces.sh"
    cat "$ROOT/requirements.txt" "$ROOT/requirements-interfaces.txt" 2>/dev/null || true
    echo "$PY $PYVER ${NEED[*]}"
  } | sha256sum | cut -c1-16
}
install_hooks() {  # see the header: sys.path entry and library directory for the bootstrapper
  printf '%s\n' "$PREFIX_SITE" >"$SITE/$PTH_NAME"
  ln -sfn "$PREFIX/lib" "$SITE/$LIBS_NAME"
}
# Verify one package in a fresh process: it imports from the prefix, the C type support of its
# probe message loads, and its type hashes are the expected ones.
verify() {
  local pkg="$1"
  # shellcheck disable=SC2086  # EXPECTED holds space-separated name=hash words
  env -u _ROS_WHEELS_BOOTSTRAP_COMPLETE "$PY" - "$PREFIX" "$pkg" "${PROBE_MSG[$pkg]}" \
    ${EXPECTED[$pkg]} <<'EOF'
import importlib
import json
import sys
from pathlib import Path

prefix, pkg, probe, *expected = sys.argv[1:]
mod = importlib.import_module(pkg)
if not mod.__file__.startswith(prefix + "/"):
    sys.exit(f"{pkg} imported from {mod.__file__}, not from {prefix}")
msg = getattr(importlib.import_module(pkg + ".msg"), probe)
msg.__class__.__import_type_support__()
if msg._TYPE_SUPPORT is None:
    sys.exit(f"the type support of {pkg}/msg/{probe} did not load")
for item in expected:
    name, want = item.split("=")
    file = Path(prefix) / "share" / pkg / "msg" / (name.rsplit("/", 1)[1] + ".json")
    got = {h["type_name"]: h["hash_string"] for h in json.loads(file.read_text())["type_hashes"]}
    if got.get(name) != want:
        sys.exit(f"type hashes {got}; expected {want} for {name}")
EOF
}
verify_all() {
  for pkg in "${NEED[@]}"; do verify "$pkg" || return 1; done
}
built_all() {
  for pkg in "${NEED[@]}"; do [[ -d "$PREFIX_SITE/$pkg" ]] || return 1; done
}
WANT="$(inputs_hash)"
if ((!FORCE)) && [[ -f "$STAMP" && "$(cat "$STAMP")" == "$WANT" ]] && built_all; then
  hooked=1
  for pkg in "${NEED[@]}"; do [[ "${ORIGIN[$pkg]}" == "$PREFIX"/* ]] || hooked=0; done
  ((hooked)) && [[ -L "$SITE/$LIBS_NAME" ]] && exit 0
  install_hooks
  if verify_all; then
    log "restored the hooks of the generated interface packages"
    exit 0
  fi
fi

# 3. Build from scratch (a build happens only when an input changed).
command -v cmake >/dev/null || die "cmake not found (Debian package cmake; ./dev setup installs it)"
command -v c++ >/dev/null || die "no C++ compiler (Debian package g++; ./dev setup installs it)"
command -v make >/dev/null || die "make not found (Debian package make; ./dev setup installs it)"
log "building ${NEED[*]} into $PREFIX (about 15 s each)"
start=$SECONDS
rm -rf "$PREFIX"
remove_hooks
# AMENT_PREFIX_PATH is for the build only: rosidl finds the available type supports through
# the ament index of the venv. The interpreter is the venv's, so NumPy and the generators match.
export AMENT_PREFIX_PATH="$VENV"
export CMAKE_BUILD_PARALLEL_LEVEL=2
for pkg in "${NEED[@]}"; do
  BUILD="$BUILD_ROOT/$pkg"
  rm -rf "$BUILD"
  mkdir -p "$BUILD"
  LOGFILE="$BUILD/build.log"
  run() {
    if ! "$@" >>"$LOGFILE" 2>&1; then
      tail -n 40 "$LOGFILE" >&2
      die "failed: $* (full log: $LOGFILE)"
    fi
  }
  run cmake -S "$ROOT/interfaces/$pkg" -B "$BUILD" \
    -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_PREFIX_PATH="$VENV" \
    -DCMAKE_INSTALL_PREFIX="$PREFIX" \
    -DPython3_EXECUTABLE="$PY" \
    -DBUILD_TESTING=OFF
  run cmake --build "$BUILD" --parallel 2
  run cmake --install "$BUILD"
  [[ -d "$PREFIX_SITE/$pkg" ]] || die "install did not produce $PREFIX_SITE/$pkg"
done
install_hooks
if ! verify_all; then
  remove_hooks
  die "a built interface package does not work (hooks removed; build logs: $BUILD_ROOT/*/build.log)"
fi
echo "$WANT" >"$STAMP"
log "${NEED[*]} built and verified in $((SECONDS - start)) s"
