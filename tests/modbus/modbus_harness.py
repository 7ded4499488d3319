"""Shared pieces of the Python Modbus tests: start modbus_test_server, talk
to it over stdin/stdout, decode registers, run test_* functions.

Each test script is run by CTest as `python3 test_X.py PATH/modbus_test_server`
and exits 0 (all passed) or 1 (a failure). A missing client tool is a
failure too: the real peers are the point of these tests, and
scripts/install-deps.sh installs them.
The functions are named test_* so pytest can collect them too (then the
server path comes from $MODBUS_TEST_SERVER)."""

import os
import queue
import struct
import subprocess
import sys
import threading
import time
import traceback

SKIP = 77

# Register offsets in an axis block (register_map.h, config/modbus-map.md).
STRIDE = 64
ANGLE_F32, ANGLE_MILLI_I32, RATE_F32, SIGMA_F32 = 0, 2, 4, 6
STATUS, POINTS, COUNTER_U32, SEQUENCE_U64 = 8, 9, 10, 12
AGE_MS_U32, STALE, VALID, CAPTURE_WALL_US_U64 = 16, 18, 19, 20
AXIS, STALE_TIMEOUT_MS, COMMANDS_ACCEPTED, RATE_VALID = 24, 25, 26, 27
TARE_COMMAND, DIRECTION, TARE_OFFSET_F32, ENABLE = 32, 33, 34, 36
USED = 37

STATUS_OK, STATUS_NO_TARGET, STATUS_CAMERA_FAULT, STATUS_STALE = 1, 2, 16, 32
STATUS_CALIBRATION_MISMATCH = 0x100


def fail_missing_peer(reason):
    # A missing loopback peer (a tool or module the test talks to) fails the test: such
    # peers are installable anywhere, so their absence is never a skip.
    print("FAIL: " + reason + " (scripts/install-deps.sh installs it)")
    sys.exit(1)


def require_pymodbus(serial=False):
    """Fails unless pymodbus >= 3.10 (device_id=, convert_from_registers) and,
    for RTU, pyserial are importable. Debian 12's python3-pymodbus is 3.0."""
    try:
        import pymodbus
    except ImportError:
        fail_missing_peer("pymodbus is not installed (pip install 'pymodbus>=3.10')")
    version = tuple(int(x) for x in pymodbus.__version__.split(".")[:2] if x.isdigit())
    if version < (3, 10):
        fail_missing_peer("pymodbus %s is too old; the tests need >= 3.10"
                          " (pip install 'pymodbus>=3.10')" % pymodbus.__version__)
    if serial:
        try:
            import serial as _  # noqa: F401
        except ImportError:
            fail_missing_peer("pyserial is not installed (apt-get install python3-serial)")


def server_path():
    if len(sys.argv) > 1:
        return sys.argv[1]
    return os.environ.get("MODBUS_TEST_SERVER", "modbus_test_server")


def words(regs, offset, n, low_first):
    w = list(regs[offset:offset + n])
    return list(reversed(w)) if low_first else w


def u32(regs, offset, low_first=False):
    a, b = words(regs, offset, 2, low_first)
    return (a << 16) | b


def i32(regs, offset, low_first=False):
    return struct.unpack(">i", struct.pack(">I", u32(regs, offset, low_first)))[0]


def f32(regs, offset, low_first=False):
    return struct.unpack(">f", struct.pack(">I", u32(regs, offset, low_first)))[0]


def u64(regs, offset, low_first=False):
    v = 0
    for w in words(regs, offset, 4, low_first):
        v = (v << 16) | w
    return v


def as_f32(x):
    """x rounded to float32, as the server stores it."""
    return struct.unpack(">f", struct.pack(">f", x))[0]


class TestServer:
    """modbus_test_server as a child process."""

    def __init__(self, *args):
        self.proc = subprocess.Popen([server_path(), *map(str, args)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     bufsize=1)
        self.lines = queue.Queue()
        self.commands = queue.Queue()
        threading.Thread(target=self._reader, daemon=True).start()
        first = self._line(5.0)
        if not first.startswith("listening "):
            raise RuntimeError("server did not start: %r %s" % (first, self.proc.stderr.read()))
        self.where = first.split(" ", 1)[1]
        self.port = int(self.where) if self.where.isdigit() else None

    def _reader(self):
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            (self.commands if line.startswith("command ") else self.lines).put(line)
        self.lines.put("<eof>")

    def _line(self, timeout):
        return self.lines.get(timeout=timeout)

    def send(self, line):
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        reply = self._line(5.0)
        if reply.startswith("error") or reply == "<eof>":
            raise RuntimeError("%s -> %s" % (line, reply))
        return reply

    def update(self, axis, seq, counter, angle, rate, sigma, points, status, valid=1, rate_valid=1):
        self.send("update %d %d %d %.17g %.17g %.17g %d %d %d %d" %
                  (axis, seq, counter, angle, rate, sigma, points, status, valid, rate_valid))

    def command(self, timeout=3.0):
        """Next 'command AXIS KIND VALUE' the server got from a client, as a tuple."""
        _, axis, kind, value = self.commands.get(timeout=timeout).split()
        return int(axis), kind, float(value)

    def stats(self):
        return dict(kv.split("=") for kv in self.send("stats").split()[1:])

    def close(self):
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write("quit\n")
                self.proc.stdin.flush()
                self.proc.wait(timeout=5)
            except Exception:
                self.proc.kill()
                self.proc.wait()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def run(namespace):
    tests = [(n, f) for n, f in sorted(namespace.items()) if n.startswith("test_") and callable(f)]
    failed = 0
    for name, fn in tests:
        t0 = time.monotonic()
        try:
            fn()
            print("PASS %s (%.2f s)" % (name, time.monotonic() - t0))
        except Exception:
            failed += 1
            print("FAIL %s" % name)
            traceback.print_exc()
        sys.stdout.flush()
    print("%d passed, %d failed" % (len(tests) - failed, failed))
    sys.exit(1 if failed else 0)
