"""One goniod, two axes (rudder and elevator) on two synthetic cameras with
different trajectories: both publish on CAN (ids 0x120.. and 0x130..) and in
Modbus blocks 0 and 64, each matching its own trajectory."""
import os
import sys
import tempfile
import time

import cantools
from pymodbus.client import ModbusTcpClient

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import DBC, SCENE, Goniod, fail, free_port, read_candump, sine, wrap_deg

AXES = {"rudder": (15.0, 0.2), "elevator": (8.0, 0.35)}


def axis_block(name, ampl, freq):
    return f"""  - name: {name}
    calibration: {SCENE}
    camera:
      backend: synthetic
      fps: 15
      synthetic:
        scene: {SCENE}
        mode: grid
        grid_step_deg: 0.002
        time_origin: epoch
        trajectory: {{kind: sine, amplitude_deg: {ampl}, frequency_hz: {freq}}}
"""


def main():
    tmp = tempfile.mkdtemp(prefix="goniod-2ax-")
    port = free_port()
    text = f"""state_dir: {tmp}/state
stale_timeout_ms: 400
session_log: {tmp}/session.csv
axes:
{axis_block("rudder", *AXES["rudder"])}{axis_block("elevator", *AXES["elevator"])}outputs:
  can: {{transport: log, log_path: {tmp}/can.log}}
  modbus: {{transport: tcp, address: 127.0.0.1, port: {port}}}
"""
    g = Goniod(text, tmp=tmp)
    try:
        if not g.read_notify("READY=1", timeout=30):
            fail("no READY=1; stderr:\n" + g.log())
        time.sleep(3)
        c = ModbusTcpClient("127.0.0.1", port=port, timeout=1)
        c.connect()
        seen = {}
        for k, (name, (ampl, freq)) in enumerate(AXES.items()):
            for _ in range(20):
                r = c.read_input_registers(64 * k, count=26, device_id=1).registers
                if r[19]:
                    break
                time.sleep(0.1)
            a = c.convert_from_registers(r[0:2], c.DATATYPE.FLOAT32, word_order="big")
            t = c.convert_from_registers(r[20:24], c.DATATYPE.UINT64, word_order="big") * 1e-6
            if not r[19] or r[24] != k:
                fail(f"Modbus block {k} ({name}): valid {r[19]}, axis register {r[24]}")
            if abs(wrap_deg(a - sine(t, ampl, freq))) > 0.02:
                fail(f"Modbus {name}: {a} vs trajectory {sine(t, ampl, freq)}")
            seen[name] = a
        c.close()
        g.stop()
        db = cantools.database.load_file(DBC)
        dec = [(db.get_message_by_frame_id(fid).name, db.get_message_by_frame_id(fid).decode(d, decode_choices=False))
               for _, fid, d in read_candump(os.path.join(tmp, "can.log"))]
        for k, (name, (ampl, freq)) in enumerate(AXES.items()):
            checked = 0
            for i, (mname, s) in enumerate(dec):
                if mname != f"GONIO_A{k}_ANGLE" or not s["Ok"]:
                    continue
                tc = next((s2["CaptureTime"] * 1e-6 for m2, s2 in dec[i + 1:i + 4]
                           if m2 == f"GONIO_A{k}_TIME" and s2["Counter"] == s["Counter"]), None)
                if tc is None:
                    continue
                err = abs(wrap_deg(s["Angle"] - sine(tc, ampl, freq)))
                if err > 0.02:
                    fail(f"CAN {name} off its trajectory by {err:.4f} deg")
                checked += 1
            if checked < 10:
                fail(f"only {checked} CAN angles checked for {name}")
        print(f"ok: two axes, Modbus {seen}, CAN frames of both axes on their trajectories")
    finally:
        g.stop()
        g.cleanup()


if __name__ == "__main__":
    main()
