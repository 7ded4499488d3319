"""goniod started while its camera is not there (a folder camera whose folder
does not exist yet) keeps running with the axis in camera fault (Modbus and
CAN say so, no angle is ok), retries, and measures once the camera appears,
with angles at the images' known angles; READY=1 only then."""
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time

import cantools
from pymodbus.client import ModbusTcpClient

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import DBC, GONIO, Goniod, fail, free_port, read_candump, read_session  # noqa: E402
from test_goniod_buses_faults import read_block  # noqa: E402

STATUS_CAMERA_FAULT = 0x10


def main():
    tmp = tempfile.mkdtemp(prefix="goniod-retry-")
    sim = os.path.join(tmp, "sim")
    subprocess.run([GONIO, "simulate", "--out", sim, "--placement", "oblique", "--frames", "4",
                    "--calibration-frames", "3", "--occluded-fraction", "0", "--quiet"], check=True,
                   capture_output=True)
    truth = {}
    with open(os.path.join(sim, "truth.csv")) as f:
        next(f)
        for line in f:
            name, a, _ = line.strip().split(",")
            truth[name] = float(a)
    frames = os.path.join(tmp, "frames")  # not there yet
    port = free_port()
    g = Goniod(f"""
state_dir: {tmp}/state
stale_timeout_ms: 500
session_log: {tmp}/session.csv
axes:
  - name: rudder
    calibration: {sim}/truth_axis.yaml
    tracking: false
    camera: {{backend: folder, path: {frames}, fps: 10, loop: true}}
outputs:
  can: {{transport: log, log_path: {tmp}/can.log}}
  modbus: {{transport: tcp, address: 127.0.0.1, port: {port}}}
""", tmp=tmp)
    halt = threading.Event()

    def read_notify_until_halted():  # a full notify socket would block goniod's loop
        while not halt.is_set():
            g.read_notify(timeout=0.2)

    drain = threading.Thread(target=read_notify_until_halted, daemon=True)
    drain.start()
    try:
        time.sleep(3.0)
        if g.proc.poll() is not None:
            fail("goniod exited when its camera was not there:\n" + g.log())
        c = ModbusTcpClient("127.0.0.1", port=port, timeout=1)
        if not c.connect():
            fail("no Modbus server while the camera is absent")
        b = read_block(c)
        if not b or b["valid"] or not b["status"] & STATUS_CAMERA_FAULT:
            fail(f"while the camera is absent Modbus shows {b}")
        if "retrying every second" not in g.log():
            fail("goniod did not say it retries the camera:\n" + g.log())
        if any(m.startswith("READY=1") for _, m in g.messages):
            fail("READY=1 before any camera streamed")
        t_appear = time.time()
        shutil.copytree(os.path.join(sim, "test"), frames)
        end = time.time() + 15
        while time.time() < end and not (b := read_block(c))["valid"]:
            time.sleep(0.05)
        if not b["valid"]:
            fail("no valid angle after the camera appeared:\n" + g.log())
        print(f"camera appeared: valid angles after {time.time() - t_appear:.2f} s")
        time.sleep(1.5)
        c.close()
        if not any(m.startswith("READY=1") for _, m in g.messages):
            fail("no READY=1 after the camera appeared")
    finally:
        g.signal(15)
        g.proc.wait(20)
        halt.set()
        drain.join()
        rc = g.stop()
    if rc != 0:
        fail(f"goniod exited with {rc}:\n" + g.log())

    db = cantools.database.load_file(DBC)
    angles = [db.decode_message(fid, data, decode_choices=False) for _, fid, data in read_candump(
        os.path.join(tmp, "can.log")) if db.get_message_by_frame_id(fid).name == "GONIO_A0_ANGLE"]
    before = [s for s in angles if s["CameraFault"]]
    if not before or any(s["Ok"] for s in before):
        fail("no CAN frame said camera fault while the camera was absent, or one said ok with it")
    rows = [r for r in read_session(os.path.join(tmp, "session.csv")) if r["valid"]]
    names = sorted(truth)  # the folder camera plays the frames in name order, looping
    worst = max(min(abs(r["angle"] - truth[n]) for n in names) for r in rows)
    if len(rows) < 5 or worst > 0.02:
        fail(f"{len(rows)} valid angles, worst {worst:.4f} deg from the nearest rendered angle")
    print(f"ok: camera fault while absent ({len(before)} CAN frames), then {len(rows)} angles "
          f"within {worst:.4f} deg of the rendered ones, the same goniod")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
