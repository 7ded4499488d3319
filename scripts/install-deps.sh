#!/bin/sh
# Installs the Debian 12 packages gonio needs to build and test. Idempotent:
# when everything is present it only checks (well under a second) and exits.
set -eu

PACKAGES="cmake ninja-build g++ pkg-config libopencv-dev libceres-dev libeigen3-dev \
libyaml-cpp-dev libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev \
libmodbus-dev libsystemd-dev can-utils mbpoll socat iproute2 python3 python3-pip clang-format \
libaravis-dev libusb-1.0-0-dev aravis-tools-cli libcamera-dev libcamera-ipa \
make gcc-12 libelf1 v4l-utils libjpeg-dev \
lintian help2man"
# Test peers from PyPI (decode CAN logs with the shipped DBC, poll the Modbus server).
PY_PACKAGES="cantools pymodbus pyserial"

missing=""
for p in $PACKAGES; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing="$missing $p"
  fi
done

install_python() {
  if python3 -c "import cantools, pymodbus, serial" 2>/dev/null; then return 0; fi
  echo "install-deps: installing from PyPI: $PY_PACKAGES"
  # shellcheck disable=SC2086
  python3 -m pip install --quiet $PY_PACKAGES 2>/dev/null ||
    python3 -m pip install --quiet --break-system-packages $PY_PACKAGES
}

# The SocketCAN and V4L2 tests run in the project's QEMU VM on Debian's kernel
# (tests/vm/run-in-vm.sh). Its setup installs qemu-system-x86, caches the
# kernel and an initramfs in /var/tmp/gonio-vm (about 440 MB, 75 MB downloaded,
# once; later runs only check) and builds the modules Debian does not ship
# (tests/vm/modules/*.sh: make, gcc-12 and libelf1 above build them). Without
# it those tests skip, saying why.
setup_vm() {
  vm="$(dirname "$0")/../tests/vm/run-in-vm.sh"
  extra=$(for f in "$(dirname "$0")"/../tests/vm/modules/*.sh; do [ -f "$f" ] && basename "$f" .sh; done)
  # shellcheck disable=SC2086
  "$vm" --check $extra >/dev/null 2>&1 && return 0
  echo "install-deps: setting up the test VM (qemu, Debian kernel; once)"
  as_root=""
  [ "$(id -u)" -eq 0 ] || as_root="sudo"
  $as_root "$vm" --setup >/dev/null || echo "install-deps: warning: VM setup failed; the VM tests will skip" >&2
}

if [ -z "$missing" ]; then
  echo "install-deps: all build dependencies are installed"
  install_python
  setup_vm
  exit 0
fi

echo "install-deps: installing:$missing"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    SUDO="sudo"
  else
    echo "install-deps: run as root (or install sudo) to install:$missing" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
# Update the package lists only when they are missing or when a first try fails.
if [ -z "$(ls -A /var/lib/apt/lists 2>/dev/null | grep -v -e '^lock$' -e '^partial$' || true)" ]; then
  $SUDO apt-get update
fi
# shellcheck disable=SC2086
if ! $SUDO apt-get install -y --no-install-recommends $missing; then
  $SUDO apt-get update
  # shellcheck disable=SC2086
  $SUDO apt-get install -y --no-install-recommends $missing
fi
install_python
setup_vm
