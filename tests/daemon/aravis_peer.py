"""Helpers for goniod through Aravis' fake GigE Vision camera
(tests/tools/fake_gige_camera.cpp): a private network namespace, the fake
camera as a process, its truth log, and the truth of a frame from its time."""
import bisect
import fcntl
import os
import socket
import struct
import subprocess
import sys
import time

from goniod_harness import BIN

FAKE = os.path.join(BIN, "bin", "fake_gige_camera")
IN_NETNS = "GONIO_PRIVATE_NETNS"


def skip(why):
    print("skip:", why)
    sys.exit(77)


def require_aravis():
    if os.environ.get("GONIO_HAVE_ARAVIS", "").upper() not in ("ON", "1", "TRUE"):
        skip("this build has no Aravis backend (WITH_ARAVIS off or libaravis-dev missing)")
    if not os.path.exists(FAKE):
        print(f"FAIL: Aravis is built but {FAKE} is not (build the fake_gige_camera target)")
        sys.exit(1)


def _loopback_up():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        SIOCGIFFLAGS, SIOCSIFFLAGS, IFF_UP, IFF_RUNNING = 0x8913, 0x8914, 0x1, 0x40
        flags = struct.unpack("16sH14x", fcntl.ioctl(s, SIOCGIFFLAGS, struct.pack("16sH14x", b"lo", 0)))[1]
        fcntl.ioctl(s, SIOCSIFFLAGS, struct.pack("16sH14x", b"lo", flags | IFF_UP | IFF_RUNNING))
    finally:
        s.close()


def in_private_network(script, require=False):
    """Runs `script` again inside a new network namespace (loopback only: no
    broadcast leaves the machine, no other test's fake camera shares GVCP port
    3956) and exits with its code. Returns in the re-run process (loopback up),
    or when unshare is not permitted: then the test skips if `require`, else
    runs on the host's loopback (opened by address, no broadcast)."""
    if os.environ.get(IN_NETNS):
        _loopback_up()
        return True
    for cmd in (["unshare", "-n"], ["unshare", "-r", "-n"]):
        try:
            ok = subprocess.run(cmd + ["true"], capture_output=True, timeout=10).returncode == 0
        except (OSError, subprocess.TimeoutExpired):
            ok = False
        if ok:
            env = dict(os.environ, **{IN_NETNS: "1"})
            sys.exit(subprocess.run(cmd + [sys.executable, script] + sys.argv[1:], env=env).returncode)
    if require:
        skip("unshare -n (a private network namespace) is not permitted here")
    print("note: unshare -n is not permitted; using the host's loopback")
    return False


class FakeCamera:
    """fake_gige_camera as a process, its truth in `truth_path`."""

    def __init__(self, scene, truth_path, *extra):
        self.truth_path = truth_path
        self.proc = subprocess.Popen([FAKE, "--scene", scene, "--truth", truth_path, *extra],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        line = self.proc.stdout.readline()
        if not line.startswith("ready"):
            raise AssertionError(f"fake camera did not start: {line}{self.proc.stderr.read()}")

    def command(self, text):
        self.proc.stdin.write(text + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline().strip()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(10)


class Truth:
    """Every frame the fake camera(s) filled: (t_fill_s, frame_id, angle)."""

    def __init__(self, paths):
        self.frames = []
        for p in paths:
            with open(p) as f:
                for line in f:
                    v = line.strip().split(",")
                    if len(v) == 3:
                        self.frames.append((int(v[1]) * 1e-9, int(v[0]), float(v[2])))
        self.frames.sort()
        self.times = [t for t, _, _ in self.frames]

    def latest_before(self, t):
        """The last frame filled at or before t (a frame arrives after its fill), or None."""
        i = bisect.bisect_right(self.times, t) - 1
        return self.frames[i] if i >= 0 else None

    def offset(self, rows):
        """(frame id - 1 - sequence) mod 65535 of these rows' frames (GVSP ids
        are 1..65535): the least, circularly, of the offsets of the last frame
        filled before each row's capture stamp (a frame was filled before it
        arrived; the rows that arrived within a frame period give it). None
        without rows."""
        offsets = []
        for r in rows:
            f = self.latest_before(r["t_wall"] + 1e-6)
            if f is None:
                return None
            offsets.append((f[1] - 1 - r["sequence"]) % 65535)
        if not offsets:
            return None
        mode = max(set(offsets), key=offsets.count)
        return min(offsets, key=lambda d: (d - mode + 32768) % 65535)

    def frames_by_sequence(self, rows, max_lag_s=1.0):
        """The frame each session row (of one camera run: goniod's sequence
        counts that camera's frame ids, gaps included) showed, as
        {t_capture_wall_us: (t_fill_s, frame_id, angle)}, or None if that does
        not fit every row (a frame id counted wrong, a reconnection in between).
        A row's frame was filled at or before its capture stamp, so its frame
        id is at most the last one filled by then: offset (id - sequence) =
        the least of those over the rows (offset()), and every row's fill then
        lies at most max_lag_s before its capture stamp."""
        by_id = {fid: (t, fid, a) for t, fid, a in self.frames}
        rows = [r for r in rows if r["t_arrival"] > 0]  # not a stale re-announcement
        k = self.offset(rows)
        if k is None:
            return None
        out = {}
        for r in rows:
            f = by_id.get((r["sequence"] + k) % 65535 + 1)
            if f is None or not -1e-6 <= r["t_wall"] - f[0] <= max_lag_s:
                return None
            out[round(r["t_wall"] * 1e6)] = f
        return out

    def angle_at(self, t_capture, window_s):
        """The angle every frame filled within window_s before t_capture showed,
        or None if they differ (a step of the staircase) or there is none."""
        lo = bisect.bisect_left(self.times, t_capture - window_s)
        hi = bisect.bisect_right(self.times, t_capture)
        angles = {a for _, _, a in self.frames[lo:hi]}
        return angles.pop() if len(angles) == 1 else None


def wait_for(pred, timeout, step=0.05):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(step)
    return None
