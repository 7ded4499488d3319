"""The moved-camera alarm end to end: goniod measures a synthetic camera whose
image has moved by 2 px since the calibration (the scene's principal point is
shifted). No angle may go out as ok; after mismatch_alarm_frames consecutive
misfits the CalibrationMismatch bit is set on CAN (decoded by cantools with
the shipped DBC) and Modbus (read by pymodbus), STATUS= and the log say it.
A SIGHUP with a calibration that fits the camera again clears the alarm, and
the angles that follow match the trajectory."""
import os
import re
import signal
import sys
import tempfile

import cantools
from pymodbus.client import ModbusTcpClient

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import (DBC, SCENE, Goniod, config_text, fail, free_port, read_candump,
                            read_session, wrap_deg)

SHIFT_PX = 2.0
ALARM_FRAMES = 5
MISMATCH_BIT = 1 << 8
STATUS_REG, VALID_REG = 8, 19


def shifted_scene(dst, shift_px):
    """The shipped scene with its principal point cx moved by shift_px."""
    text = open(SCENE).read()
    m = re.search(r"camera_matrix:.*?data:\s*\[([^\]]*)\]", text, re.S)
    v = [x.strip() for x in m.group(1).split(",")]
    v[2] = repr(float(v[2]) + shift_px)
    with open(dst, "w") as f:
        f.write(text[:m.start(1)] + " " + ", ".join(v) + " " + text[m.end(1):])


def read_status(port):
    c = ModbusTcpClient("127.0.0.1", port=port, timeout=1)
    if not c.connect():
        fail("cannot connect to goniod's Modbus server")
    rr = c.read_input_registers(0, count=20, device_id=1)
    c.close()
    if rr.isError():
        fail(f"Modbus read failed: {rr}")
    return rr.registers[STATUS_REG], rr.registers[VALID_REG]


def check_alarm_phase(g, tmp, port):
    status, valid = read_status(port)
    if not status & MISMATCH_BIT or valid:
        fail(f"Modbus: status 0x{status:04x} valid {valid}: expected the CalibrationMismatch bit, not valid")
    # Measurements only (the stale publisher's rows in between carry no truth).
    rows = [r for r in read_session(os.path.join(tmp, "session.csv")) if r["truth"] == r["truth"]]
    if len(rows) < ALARM_FRAMES + 8:
        fail(f"only {len(rows)} measurements in the moved-camera phase")
    if any(r["valid"] for r in rows):
        fail("an angle from the moved camera was published as valid")
    if any(r["status"] & 1 for r in rows[ALARM_FRAMES - 1:]):
        fail("a measurement says ok (status bit 0) while the alarm stands")
    first_alarm = next((i for i, r in enumerate(rows) if r["status"] & MISMATCH_BIT), None)
    if first_alarm != ALARM_FRAMES - 1:
        fail(f"alarm bit first at measurement {first_alarm}, expected within {ALARM_FRAMES} frames")
    if "ALARM: the calibration no longer fits" not in g.log():
        fail("the log does not say the calibration no longer fits:\n" + g.log())
    if not any("ALARM" in m for _, m in g.messages if m.startswith("STATUS=")):
        fail(f"no STATUS= with the alarm; got {[m for _, m in g.messages][-5:]}")
    return len(rows), first_alarm + 1


def check_can(tmp, n_alarm_rows):
    db = cantools.database.load_file(DBC)
    angle = db.get_message_by_name("GONIO_A0_ANGLE")
    frames = [(t, fid, data) for t, fid, data in read_candump(os.path.join(tmp, "can.log"))
              if fid == angle.frame_id]
    decoded = [angle.decode(data, decode_choices=False) for _, _, data in frames]
    alarm = [d for d in decoded[:n_alarm_rows] if d["CalibrationMismatch"] == 1]
    if len(alarm) < n_alarm_rows - ALARM_FRAMES - 5:
        fail(f"CAN: {len(alarm)} of the first {n_alarm_rows} ANGLE frames carry CalibrationMismatch")
    if any(d["Ok"] == 1 and d["CalibrationMismatch"] == 1 for d in decoded):
        fail("CAN: an ANGLE frame has both Ok and CalibrationMismatch")
    return decoded


def main():
    port = free_port()
    tmp = tempfile.mkdtemp(prefix="goniod-mismatch-")
    moved = os.path.join(tmp, "moved-scene.yaml")
    shifted_scene(moved, SHIFT_PX)
    cal = os.path.join(tmp, "axis.yaml")
    with open(SCENE) as f, open(cal, "w") as o:
        o.write(f.read())
    text = config_text(tmp, port, calibration=cal).replace(f"scene: {SCENE}", f"scene: {moved}")
    text = text.replace("    camera:\n", f"    mismatch_alarm_frames: {ALARM_FRAMES}\n    camera:\n", 1)
    g = Goniod(text, tmp=tmp)
    try:
        if not g.read_notify("READY=1", timeout=20):
            fail("no READY=1 from goniod; stderr:\n" + g.log())
        g.read_notify(timeout=4.0)
        n_alarm, first_alarm = check_alarm_phase(g, tmp, port)
        # Recalibrated: a calibration of the moved camera fits again.
        with open(moved) as f, open(cal + ".new", "w") as o:
            o.write(f.read())
        os.replace(cal + ".new", cal)
        g.signal(signal.SIGHUP)
        if not g.read_notify("READY=1", timeout=10):
            fail("no READY=1 after SIGHUP")
        g.read_notify(timeout=2.0)
        status, valid = read_status(port)
        rc = g.stop()
        if rc != 0:
            fail(f"goniod exited with {rc}; stderr:\n" + g.log())
        if status & MISMATCH_BIT or not valid:
            fail(f"after recalibration Modbus status 0x{status:04x} valid {valid}")
        if "alarm cleared" not in g.log():
            fail("the log does not say the alarm cleared:\n" + g.log())
        rows = [r for r in read_session(os.path.join(tmp, "session.csv"))
                if r["truth"] == r["truth"]][n_alarm:]
        ok = [r for r in rows if r["valid"]]
        if len(ok) < 10:
            fail(f"only {len(ok)} valid angles after recalibration")
        worst = max(abs(wrap_deg(r["angle"] - r["truth"])) for r in ok)
        if worst > 0.02:
            fail(f"after recalibration an angle is {worst:.4f} deg off the truth")
        check_can(tmp, n_alarm)
        print(f"PASS: alarm from measurement {first_alarm} ({n_alarm} refused), cleared by reload; "
              f"{len(ok)} angles after, worst {worst:.4f} deg")
    finally:
        if g.proc.poll() is None:
            g.stop()
        if os.environ.get("KEEP_TMP") is None:
            g.cleanup()


if __name__ == "__main__":
    main()
