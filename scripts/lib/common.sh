# Shared by scripts/*.sh: Debian package installation and the CMake build.
# Sourced, not run. Everything comes from Debian's packages; nothing is downloaded at build time.

RACETICK_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"

# The packages every build needs (compiler, CMake, Ninja and the library's dependencies).
RACETICK_BUILD_PACKAGES=(g++ cmake ninja-build pkg-config libeigen3-dev libopencv-dev nlohmann-json3-dev)

log() { printf '\033[1m[racetick]\033[0m %s\n' "$*" >&2; }
die() { printf '\033[1;31m[racetick] error:\033[0m %s\n' "$*" >&2; exit 1; }

# ensure_packages PKG...: installs the Debian packages that are missing (as root, or via sudo).
ensure_packages() {
  local missing=()
  local pkg
  for pkg in "$@"; do
    if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$pkg")
    fi
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  log "installing Debian packages: ${missing[*]}"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null 2>&1 || die "need root or sudo to install: ${missing[*]}"
    sudo="sudo"
  fi
  $sudo apt-get update -qq || die "apt-get update failed"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" \
    >/dev/null || die "apt-get install failed for: ${missing[*]}"
}

# build_preset PRESET [-D... configure args] [--target T ...]: configures and builds one CMake
# preset; with --target, only those targets are built.
build_preset() {
  local preset="$1"
  shift
  local configure_args=() build_args=()
  while [ $# -gt 0 ]; do
    if [ "$1" = "--target" ]; then
      build_args+=(--target "$2")
      shift 2
    else
      configure_args+=("$1")
      shift
    fi
  done
  log "configuring preset '$preset'"
  cmake -S "$RACETICK_ROOT" --preset "$preset" "${configure_args[@]}" >/dev/null ||
    die "configure ($preset) failed"
  log "building preset '$preset' (jobs: $(nproc))"
  local build_start
  build_start=$(date +%s)
  cmake --build "$RACETICK_ROOT/build/$preset" --parallel "$(nproc)" "${build_args[@]}" ||
    die "build ($preset) failed"
  log "built preset '$preset' in $(( $(date +%s) - build_start )) s"
}
