"""goniod's buses under faults, with real peers: pymodbus and mbpoll read the
Modbus TCP server while the synthetic camera stalls (stale / camera fault
within 100 ms of the stale timeout on Modbus and CAN, recovery after), while
clients misbehave (garbage, 50 connections at once), and after the camera
source ends. Angles read over Modbus are checked against the trajectory."""
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time

import cantools
from pymodbus.client import ModbusTcpClient

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import (DBC, Goniod, config_text, fail, free_port, read_candump, read_session,
                            sine, wrap_deg)

AMPL, FREQ = 15.0, 0.2
STALE_MS = 150
STATUS_OK, STATUS_CAMERA_FAULT, STATUS_STALE = 0x1, 0x10, 0x20


def read_block(c):
    rr = c.read_input_registers(0, count=26, device_id=1)
    if rr.isError():
        return None
    r = rr.registers
    f32 = lambda a: c.convert_from_registers(r[a:a + 2], c.DATATYPE.FLOAT32, word_order="big")
    i32 = lambda a: c.convert_from_registers(r[a:a + 2], c.DATATYPE.INT32, word_order="big")
    u32 = lambda a: c.convert_from_registers(r[a:a + 2], c.DATATYPE.UINT32, word_order="big")
    u64 = lambda a: c.convert_from_registers(r[a:a + 4], c.DATATYPE.UINT64, word_order="big")
    return {"angle": f32(0), "milli": i32(2), "rate": f32(4), "sigma": f32(6), "status": r[8],
            "points": r[9], "counter": u32(10), "age_ms": u32(16), "stale": r[18], "valid": r[19],
            "capture": u64(20) * 1e-6, "t_read": time.time()}


def abuse(port, stop):
    """Garbage bytes, a half request left hanging, and 50 connections at once."""
    socks = []
    try:
        g = socket.create_connection(("127.0.0.1", port), timeout=1)
        g.sendall(os.urandom(300))
        socks.append(g)
        h = socket.create_connection(("127.0.0.1", port), timeout=1)
        h.sendall(bytes([0, 1, 0, 0, 0, 6, 1]))  # MBAP header, no PDU: then silence
        socks.append(h)
        for _ in range(50):
            try:
                socks.append(socket.create_connection(("127.0.0.1", port), timeout=1))
            except OSError:
                pass
        while not stop.is_set():
            time.sleep(0.05)
    finally:
        for s in socks:
            s.close()


def main():
    tmp = tempfile.mkdtemp(prefix="goniod-faults-")
    port = free_port()
    g = Goniod(config_text(tmp, port, amplitude=AMPL, freq=FREQ, stale_ms=STALE_MS,
                           faults="stall_at_s: 4.0, stall_for_s: 1.5"), tmp=tmp)
    try:
        if not g.read_notify("READY=1", timeout=20):
            fail("no READY=1; stderr:\n" + g.log())
        t_ready = time.time()
        c = ModbusTcpClient("127.0.0.1", port=port, timeout=1)
        if not c.connect():
            fail("pymodbus cannot connect to goniod's Modbus server")
        reads, abuse_latency = [], []
        stop = threading.Event()
        abuser = None
        mb_value = None
        while time.time() < t_ready + 7.5:
            t0 = time.monotonic()
            b = read_block(c)
            dt = time.monotonic() - t0
            if b is None:
                fail("a Modbus read failed")
            reads.append(b)
            if abuser:
                abuse_latency.append(dt)
            if abuser is None and time.time() > t_ready + 1.5:
                abuser = threading.Thread(target=abuse, args=(port, stop))
                abuser.start()
            if mb_value is None and time.time() > t_ready + 1.0:
                out = subprocess.run(["mbpoll", "-m", "tcp", "-p", str(port), "-0", "-r", "0", "-c", "1",
                                      "-t", "3:float", "-B", "-1", "127.0.0.1"],
                                     capture_output=True, text=True, timeout=10)
                after = read_block(c)
                vals = [l.split(":")[1].strip() for l in out.stdout.splitlines() if l.strip().startswith("[0]")]
                if out.returncode != 0 or not vals:
                    fail("mbpoll failed: " + out.stdout + out.stderr)
                mb_value = float(vals[0])
                if after["valid"] and abs(mb_value - after["angle"]) > 1.0:
                    fail(f"mbpoll read {mb_value}, pymodbus {after['angle']} right after")
            time.sleep(0.02)
        stop.set()
        abuser.join()
        c.close()
        g.stop()

        # Valid reads agree with the trajectory at their capture time.
        valid = [r for r in reads if r["valid"]]
        if len(valid) < 50:
            fail(f"only {len(valid)} valid Modbus reads")
        worst = max(abs(wrap_deg(r["angle"] - sine(r["capture"], AMPL, FREQ))) for r in valid)
        if worst > 0.02:
            fail(f"Modbus angle off the trajectory by {worst:.4f} deg")
        for r in valid:
            if abs(r["milli"] / 1000.0 - r["angle"]) > 0.0006:
                fail(f"angle_milli {r['milli']} disagrees with angle {r['angle']}")
            if r["stale"] or not (r["status"] & STATUS_OK) or (r["status"] & STATUS_STALE):
                fail(f"valid read with stale/ok bits inconsistent: {r}")
        cs = [r["counter"] for r in reads]
        if any(b < a for a, b in zip(cs, cs[1:])):
            fail("Modbus counter went backwards")
        # Misbehaving clients did not stall the server for a well-behaved one.
        if not abuse_latency or max(abuse_latency) > 0.5:
            fail(f"reads during abuse took up to {max(abuse_latency or [9]):.3f} s")

        # The stall: stale within stale timeout + 100 ms of the last fresh capture.
        gap_start = None
        for a, b in zip(valid, valid[1:]):
            if b["capture"] - a["capture"] > 1.0:
                gap_start, gap_end = a, b
        if gap_start is None:
            fail("no stall seen in the Modbus reads")
        first_stale = next((r for r in reads if r["t_read"] > gap_start["t_read"] and r["stale"]), None)
        if first_stale is None:
            fail("Modbus never said stale during the stall")
        delay = first_stale["t_read"] - gap_start["capture"]
        if delay > (STALE_MS + 100) / 1000 + 0.05:  # + one poll interval
            fail(f"Modbus said stale {delay * 1000:.0f} ms after the last fresh frame")
        if not first_stale["status"] & STATUS_CAMERA_FAULT and not first_stale["status"] & STATUS_STALE:
            fail(f"stale read without stale/camera-fault status: {first_stale}")
        if any(r["valid"] for r in reads if gap_start["t_read"] + delay < r["t_read"] < gap_end["t_read"] - 0.2):
            fail("a valid angle was read during the stall")

        # CAN: the same story in the candump log.
        db = cantools.database.load_file(DBC)
        angle_frames = []
        for t, fid, data in read_candump(os.path.join(tmp, "can.log")):
            m = db.get_message_by_frame_id(fid)
            if m.name == "GONIO_A0_ANGLE":
                angle_frames.append((t, m.decode(data, decode_choices=False)))
        if any(s["Ok"] and s["Stale"] for _, s in angle_frames):
            fail("a CAN frame is marked both ok and stale")
        ok_frames = [(t, s) for t, s in angle_frames if s["Ok"]]
        last_ok_t = max(t for t, _ in ok_frames if t < gap_end["t_read"] - 0.5)
        first_stale_can = min((t for t, s in angle_frames if s["Stale"] and t > last_ok_t), default=None)
        if first_stale_can is None:
            fail("no stale CAN frame after the stall began")
        if first_stale_can - last_ok_t > (STALE_MS + 100) / 1000:
            fail(f"CAN said stale {1000 * (first_stale_can - last_ok_t):.0f} ms after the last ok frame")
        if not any(t > gap_end["t_read"] for t, _ in ok_frames):
            fail("CAN did not recover after the stall")
        rows = read_session(os.path.join(tmp, "session.csv"))
        during_abuse = [r for r in rows if t_ready + 1.6 < r["t_wall"] < t_ready + 3.9]
        if len(during_abuse) < 10:
            fail(f"measurement slowed during the Modbus abuse ({len(during_abuse)} in 2.3 s)")
        print(f"ok: {len(valid)} Modbus reads within {worst:.4f} deg, mbpoll {mb_value:.4f}, "
              f"stale after {delay * 1000:.0f} ms (Modbus) / {1000 * (first_stale_can - last_ok_t):.0f} ms (CAN), "
              f"max read latency under abuse {1000 * max(abuse_latency):.1f} ms")
    finally:
        g.stop()
        g.cleanup()

    # The camera source ends: camera fault and stale, and the daemon keeps running.
    tmp = tempfile.mkdtemp(prefix="goniod-end-")
    port = free_port()
    g = Goniod(config_text(tmp, port, stale_ms=STALE_MS, faults="end_after_frames: 30"), tmp=tmp)
    try:
        if not g.read_notify("READY=1", timeout=20):
            fail("no READY=1 (end test); stderr:\n" + g.log())
        time.sleep(3.5)
        if g.proc.poll() is not None:
            fail("goniod exited when the camera source ended")
        c = ModbusTcpClient("127.0.0.1", port=port, timeout=1)
        c.connect()
        b = read_block(c)
        c.close()
        if not (b["stale"] and b["status"] & STATUS_CAMERA_FAULT and not b["valid"]):
            fail(f"after the source ended Modbus shows {b}")
    finally:
        g.stop()
        g.cleanup()


if __name__ == "__main__":
    main()
