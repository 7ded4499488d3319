"""Shared helpers for goniod's end-to-end tests: a temp config, a notify
socket standing in for systemd, the process, and readers of its outputs."""
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

SRC = os.environ.get("GONIO_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
BIN = os.environ.get("GONIO_BINARY_DIR", os.path.join(SRC, "build"))
GONIOD = os.path.join(BIN, "bin", "goniod")
GONIO = os.path.join(BIN, "bin", "gonio")
SCENE = os.path.join(SRC, "config", "calibration", "synthetic-rudder.yaml")
DBC = os.path.join(SRC, "config", "gonio.dbc")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sine(t, amplitude, freq, offset=0.0):
    return offset + amplitude * math.sin(2 * math.pi * freq * t)


def wrap_deg(a):
    a = math.fmod(a, 360.0)
    if a <= -180:
        a += 360
    if a > 180:
        a -= 360
    return a


def config_text(tmp, port, *, amplitude=15.0, freq=0.2, fps=30, faults="", stale_ms=150,
                calibration=None, extra_camera="", period_ms=0, trajectory=None):
    """goniod.yaml for one axis on the synthetic camera; `trajectory` (a YAML
    flow map) replaces the default sine of `amplitude` and `freq`."""
    cal = calibration or SCENE
    trajectory = trajectory or f"{{kind: sine, amplitude_deg: {amplitude}, frequency_hz: {freq}}}"
    return f"""
state_dir: {tmp}/state
stale_timeout_ms: {stale_ms}
session_log: {tmp}/session.csv
axes:
  - name: rudder
    calibration: {cal}
    camera:
      backend: synthetic
      fps: {fps}
      synthetic:
        scene: {SCENE}
        mode: grid
        grid_step_deg: 0.002
        time_origin: epoch
        render: {{blur_px: 0.8, noise_grey: 1.5}}
        trajectory: {trajectory}
{extra_camera}
      faults: {{{faults}}}
outputs:
  can:
    transport: log
    log_path: {tmp}/can.log
    publish_period_ms: {period_ms}
  modbus:
    transport: tcp
    address: 127.0.0.1
    port: {port}
"""


class Goniod:
    """goniod as a process with NOTIFY_SOCKET pointing at our datagram socket."""

    def __init__(self, config_text_, watchdog_usec=None, tmp=None):
        self.tmp = tmp or tempfile.mkdtemp(prefix="goniod-test-")
        self.config = os.path.join(self.tmp, "goniod.yaml")
        with open(self.config, "w") as f:
            f.write(config_text_)
        self.notify_path = os.path.join(self.tmp, "notify.sock")
        self.notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        if os.path.exists(self.notify_path):
            os.unlink(self.notify_path)  # a previous run in the same folder
        self.notify.bind(self.notify_path)
        self.notify.settimeout(0.2)
        self.messages = []
        env = dict(os.environ, NOTIFY_SOCKET=self.notify_path)
        if watchdog_usec:
            env["WATCHDOG_USEC"] = str(watchdog_usec)
        self.stderr_path = os.path.join(self.tmp, "stderr.log")
        self.stderr = open(self.stderr_path, "w")
        self.proc = subprocess.Popen([GONIOD, "--config", self.config], stdout=subprocess.DEVNULL,
                                     stderr=self.stderr, cwd=self.tmp, env=env)

    def read_notify(self, until=None, timeout=15.0):
        """Collects notify messages until one contains `until` (or timeout)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                data = self.notify.recv(4096).decode()
            except socket.timeout:
                if self.proc.poll() is not None:
                    break
                continue
            for line in data.split("\n"):
                if line:
                    self.messages.append((time.monotonic(), line))
            if until and until in data:
                return True
        return False

    def signal(self, sig):
        self.proc.send_signal(sig)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.stderr.close()
        self.notify.close()
        return self.proc.returncode

    def log(self):
        with open(self.stderr_path) as f:
            return f.read()

    def cleanup(self):
        shutil.rmtree(self.tmp, ignore_errors=True)


def read_session(path):
    rows = []
    with open(path) as f:
        header = f.readline().strip().split(",")
        for line in f:
            v = line.strip().split(",")
            if len(v) != len(header):
                continue
            r = dict(zip(header, v))
            rows.append({
                "counter": int(r["counter"]), "t_wall": int(r["t_capture_wall_ns"]) * 1e-9,
                "t_mono": int(r["t_capture_mono_ns"]) * 1e-9, "t_result": int(r["t_result_mono_ns"]) * 1e-9,
                "t_published": int(r["t_published_mono_ns"]) * 1e-9,
                "t_arrival": int(r["t_arrival_mono_ns"]) * 1e-9, "sequence": int(r["sequence"]),
                "valid": r["valid"] == "1", "angle": float(r["angle_deg"]), "rate": float(r["rate_deg_s"]),
                "sigma": float(r["sigma_deg"]), "points": int(r["points"]), "status": int(r["status"]),
                "truth": float(r["truth_angle_deg"]), "rate_valid": r.get("rate_valid") == "1",
                "rate_sigma": float(r.get("rate_sigma_deg_s", "nan")),
            })
    return rows


LINE = re.compile(r"^\((\d+)\.(\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#([0-9A-F]*)$")


def read_candump(path):
    """[(t_wall_s, id, bytes)] from a candump -L style log."""
    out = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            m = LINE.match(line.strip())
            if not m:
                raise AssertionError(f"{path}:{n}: not a candump log line: {line!r}")
            out.append((int(m.group(1)) + int(m.group(2)) * 1e-6, int(m.group(4), 16), bytes.fromhex(m.group(5))))
    return out


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)
