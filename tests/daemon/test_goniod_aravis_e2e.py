"""goniod end to end through Aravis' fake GigE Vision camera, over the real
GVCP/GVSP protocol on loopback (a private network namespace when permitted).
The fake camera (tests/tools/fake_gige_camera) shows target images rendered at
known angles, a staircase in wall time, and logs what every frame showed.

1. goniod starts while the camera is absent: camera fault (CAN, Modbus), it
   keeps running and retries; the camera appears: it measures.
2. The angles published on CAN (decoded by cantools with config/gonio.dbc)
   and read over Modbus (pymodbus) are the angles the frames were rendered
   at, within the vision accuracy.
3. 5 % of GVSP packets lost: frames are lost, every one counted (the session
   log's sequence advances by exactly the frames the camera sent), and no
   wrong angle is marked ok.
4. The fake camera process stops: camera fault; it starts again: goniod
   measures again, the same goniod process."""
import os
import signal
import sys
import tempfile
import threading
import time

import cantools
from pymodbus.client import ModbusTcpClient

sys.path.insert(0, os.path.dirname(__file__))
from aravis_peer import FakeCamera, Truth, in_private_network, require_aravis, wait_for  # noqa: E402
from goniod_harness import DBC, SCENE, Goniod, fail, free_port, read_candump, read_session  # noqa: E402
from test_goniod_buses_faults import read_block  # noqa: E402

TOL_DEG = 0.02  # the vision benchmarks' goal for unoccluded frames
FPS = 50
# A measurement whose first packet arrived this soon after the last fill is
# that fill's frame (the next fill is a frame period, 20 ms, later); one that
# arrived later is not identified (it could be a frame period or more late).
IDENTIFY_S = 0.002
STATUS_CAMERA_FAULT = 0x10
LOST_AFTER_MS = 1000


def config(tmp, port):
    return f"""
state_dir: {tmp}/state
stale_timeout_ms: 300
session_log: {tmp}/session.csv
axes:
  - name: rudder
    calibration: {SCENE}
    camera:
      backend: aravis
      aravis:
        device: 127.0.0.1
        width: 640
        height: 480
        frame_rate: {FPS}
        packet_size: 16000
        lost_after_ms: {LOST_AFTER_MS}
        reopen_every_ms: 300
outputs:
  can: {{transport: log, log_path: {tmp}/can.log}}
  modbus: {{transport: tcp, address: 127.0.0.1, port: {port}}}
"""


class Reader(threading.Thread):
    """Reads goniod's Modbus block every 20 ms until stopped."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.port, self.reads, self.halt = port, [], threading.Event()

    def run(self):
        c = ModbusTcpClient("127.0.0.1", port=self.port, timeout=1)
        while not self.halt.is_set():
            if c.connect():
                b = read_block(c)
                if b:
                    self.reads.append(b)
            time.sleep(0.02)
        c.close()

    def latest(self):
        return self.reads[-1] if self.reads else None


class NotifyDrain(threading.Thread):
    """Keeps reading goniod's sd_notify socket: a full one blocks goniod's loop
    (a new network namespace queues only 10 datagrams on a Unix socket)."""

    def __init__(self, g):
        super().__init__(daemon=True)
        self.g, self.halt = g, threading.Event()

    def run(self):
        while not self.halt.is_set() and self.g.proc.poll() is None:
            self.g.read_notify(timeout=0.2)

    def wait_ready(self, timeout):
        return wait_for(lambda: any(m.startswith("READY=1") for _, m in self.g.messages), timeout)


def can_angles(tmp):
    """[(ok, angle, capture_us, camera fault, stale)] of the ANGLE frames paired with their TIME frame."""
    db = cantools.database.load_file(DBC)
    decoded = [(db.get_message_by_frame_id(fid), data) for _, fid, data in read_candump(os.path.join(tmp, "can.log"))]
    decoded = [(m.name, m.decode(d, decode_choices=False)) for m, d in decoded]
    out = []
    for i, (name, s) in enumerate(decoded):
        if name != "GONIO_A0_ANGLE":
            continue
        us = next((s2["CaptureTime"] for n2, s2 in decoded[i + 1:i + 4]
                   if n2 == "GONIO_A0_TIME" and s2["Counter"] == s["Counter"]), None)
        out.append((s["Ok"], s["Angle"], us, s["CameraFault"], s["Stale"]))
    return out


def frames_shown(rows, truth_paths):
    """{capture stamp (us): (t_fill, frame_id, angle)} of every measured frame,
    each camera process' run identified by goniod's sequence (Truth.frames_by_sequence)."""
    out = {}
    for path in truth_paths:
        t = Truth([path])
        for run in camera_runs([r for r in rows if t.times and t.times[0] <= r["t_wall"] <= t.times[-1] + 1.0]):
            m = t.frames_by_sequence(run)
            if m is None:
                fail(f"the {len(run)} measurements of a camera run of {os.path.basename(path)} do not map "
                     "onto the frames it sent by their sequence (a frame counted wrong?)")
            out.update(m)
    return out


def camera_runs(rows):
    """The rows split where goniod may have reopened the camera (no frame for
    lost_after_ms: it then counts the frame ids anew)."""
    rows = [r for r in rows if r["t_arrival"] > 0]
    runs = [[]]
    for a, b in zip([None] + rows, rows):
        if a and b["t_wall"] - a["t_wall"] > 0.9 * LOST_AFTER_MS / 1000:
            runs.append([])
        runs[-1].append(b)
    return [r for r in runs if r]


def check_angles(what, samples, shown):
    """samples: [(angle, capture_us)] marked ok; each against the angle its frame was rendered at."""
    worst, wrong, unknown = 0.0, [], 0
    for angle, us in samples:
        f = shown.get(us)
        if f is None:
            unknown += 1
            continue
        err = abs(angle - f[2])  # nan (a frame of the wrong size) is never within
        worst = max(worst, err) if err == err else worst
        if not err <= TOL_DEG:
            wrong.append((us, angle, f[2]))
    if wrong:
        fail(f"{len(wrong)} {what} angles marked ok are off the rendered angle by > {TOL_DEG} deg: {wrong[:5]}")
    if unknown or len(samples) < 30:
        fail(f"{unknown} of {len(samples)} ok {what} angles are of no frame goniod logged")
    return len(samples), worst


def check_counted(rows, truth, t0, t1):
    """Between consecutive measurements of one camera run in [t0, t1], the
    sequence advances by the frames the camera sent: every lost frame counted."""
    pairs, lost, bad = 0, 0, []
    run = [(r, truth.latest_before(r["t_wall"] + 1e-6)) for r in rows
           if t0 < r["t_wall"] < t1 and r["t_arrival"] > 0]
    for (a, fa), (b, fb) in zip(run, run[1:]):
        if b["t_wall"] - a["t_wall"] > 0.9 * LOST_AFTER_MS / 1000:
            continue  # goniod may have reopened the camera in between (frame ids counted anew)
        if not fa or not fb or b["t_wall"] - fb[0] > IDENTIFY_S or a["t_wall"] - fa[0] > IDENTIFY_S:
            continue  # frame not identified by its time (arrived late)
        sent = (fb[1] - fa[1]) % 65535  # 16-bit GVSP frame ids, 0 skipped
        pairs += 1
        lost += sent - 1
        if b["sequence"] - a["sequence"] != sent:
            bad.append((a["sequence"], b["sequence"], fa[1], fb[1]))
    if bad:
        fail(f"{len(bad)} sequence steps differ from the frames the camera sent (seq a, b, id a, b): {bad[:5]}")
    if pairs < 20:
        fail(f"only {pairs} consecutive measurements identified in the lossy phase")
    return pairs, lost


def wait_fault(reader, timeout):
    return wait_for(lambda: (r := reader.latest()) and r["status"] & STATUS_CAMERA_FAULT and not r["valid"], timeout)


def wait_valid(reader, timeout):
    return wait_for(lambda: (r := reader.latest()) and r["valid"], timeout)


def main():
    require_aravis()
    in_private_network(os.path.abspath(__file__))
    tmp = tempfile.mkdtemp(prefix="goniod-aravis-")
    port = free_port()
    truths = [os.path.join(tmp, f"truth{k}.csv") for k in range(2)]
    g = Goniod(config(tmp, port), tmp=tmp)
    reader, notify, cam = Reader(port), NotifyDrain(g), None
    try:
        # 1. No camera yet: goniod keeps running, camera fault, and retries.
        notify.start()
        reader.start()
        if not wait_fault(reader, 15):
            fail("no camera fault over Modbus while the camera is absent; stderr:\n" + g.log())
        time.sleep(2.0)
        if g.proc.poll() is not None or "retrying" not in g.log():
            fail("goniod did not keep retrying the absent camera:\n" + g.log())
        cam = FakeCamera(SCENE, truths[0], "--steps", "12", "--amplitude", "20", "--hold-ms", "400")
        t_cam, t_cam_mono = time.time(), time.monotonic()
        if not notify.wait_ready(20):
            fail("no READY=1 after the camera appeared; stderr:\n" + g.log())
        print(f"camera appeared: READY after {time.time() - t_cam:.2f} s")
        time.sleep(5.0)

        # 3. Packet loss.
        t_loss0 = time.time()
        cam.command("lost-ratio 0.05")
        time.sleep(6.0)
        cam.command("lost-ratio 0")
        t_loss1 = time.time()
        time.sleep(1.0)

        # 4. The camera process stops, then starts again.
        cam.stop()
        t_gone = time.time()
        if not wait_fault(reader, LOST_AFTER_MS / 1000 + 5):
            fail(f"no camera fault over Modbus after the camera stopped (last read {reader.latest()}); "
                 "stderr:\n" + g.log())
        print(f"camera stopped: camera fault after {time.time() - t_gone:.2f} s")
        time.sleep(1.5)
        cam = FakeCamera(SCENE, truths[1], "--steps", "12", "--amplitude", "20", "--hold-ms", "400")
        t_back = time.time()
        if not wait_valid(reader, 20):
            fail("no valid angle after the camera came back; stderr:\n" + g.log())
        print(f"camera back: valid angles after {time.time() - t_back:.2f} s")
        time.sleep(3.0)
        if g.proc.poll() is not None:
            fail("goniod exited")
        pid = g.proc.pid
    finally:
        reader.halt.set()
        if cam:
            cam.stop()
        g.signal(signal.SIGTERM)  # while the notify socket is still read
        g.proc.wait(20)
        notify.halt.set()
        notify.join()
        rc = g.stop()
    if rc != 0:
        fail(f"goniod exited with {rc}; stderr:\n" + g.log())
    if any(m.startswith("READY=1") for t, m in g.messages if t < t_cam_mono):
        fail("READY=1 before the camera appeared")

    truth = Truth(truths)
    rows = read_session(os.path.join(tmp, "session.csv"))
    shown = frames_shown(rows, truths)
    can = can_angles(tmp)
    if any(ok and (fault or stale) for ok, _, _, fault, stale in can):
        fail("a CAN frame is marked ok together with camera fault or stale")
    n_can, worst_can = check_angles("CAN", [(a, us) for ok, a, us, _, _ in can if ok], shown)
    if not any(fault for _, _, _, fault, _ in can):
        fail("no CAN frame said camera fault")
    valid_mb = [r for r in reader.reads if r["valid"]]
    n_mb, worst_mb = check_angles("Modbus", [(r["angle"], round(r["capture"] * 1e6)) for r in valid_mb], shown)
    if not any(r["valid"] and r["t_read"] > t_back for r in reader.reads):
        fail("no valid Modbus read after the camera came back")

    pairs, lost = check_counted(rows, truth, t_loss0 + 0.5, t_loss1)
    if lost == 0:
        fail("5 % packet loss lost no frame")
    in_loss = [r for r in rows if t_loss0 + 0.5 < r["t_wall"] < t_loss1]
    sent = sum(1 for t, _, _ in truth.frames if t_loss0 + 0.5 < t < t_loss1)
    print(f"ok: goniod pid {pid} throughout; {n_can} CAN angles within {worst_can:.4f} deg and "
          f"{n_mb} Modbus reads within {worst_mb:.4f} deg of the angles their frames were rendered at "
          f"({len(shown)} frames identified); at 5 % packet "
          f"loss {len(in_loss)} of {sent} frames measured, {pairs} consecutive pairs identified, "
          f"{lost} frames lost between them, every one counted in the sequence")


if __name__ == "__main__":
    main()
