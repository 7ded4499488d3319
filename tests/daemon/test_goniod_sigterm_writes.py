"""SIGTERM during a flood of Modbus writes: every write goniod acknowledged is
applied and persisted before it exits, and the exit is bounded (the figure,
goal 500 ms, is in bench/README.md: the test only bounds it)."""
import os
import signal
import sys
import tempfile
import threading
import time

from pymodbus.client import ModbusTcpClient

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import Goniod, config_text, fail, free_port


def flood(c, acked, stop):
    """Writes tare offsets 0.001, 0.002, ... as fast as goniod answers."""
    k = 0
    while not stop.is_set():
        k += 1
        v = round(k * 0.001, 3)
        try:
            r = c.write_registers(34, c.convert_to_registers(v, c.DATATYPE.FLOAT32, word_order="big"),
                                  device_id=1)
        except Exception:  # noqa: BLE001 - the server went away: the flood ends
            return
        if r.isError():
            continue  # busy (exception 6) is not an acknowledgement
        acked.append(v)


def persisted_tare(path):
    with open(path) as f:
        for line in f:
            if line.startswith("tare_deg:"):
                return float(line.split(":", 1)[1])
    fail(f"no tare_deg in {path}")


def one_run(run):
    tmp = tempfile.mkdtemp(prefix="goniod-sigterm-")
    port = free_port()
    g = Goniod(config_text(tmp, port), tmp=tmp)
    try:
        if not g.read_notify("READY=1", timeout=20):
            fail("no READY=1; stderr:\n" + g.log())
        c = ModbusTcpClient("127.0.0.1", port=port, timeout=1)
        if not c.connect():
            fail("cannot connect to Modbus")
        acked, stop = [], threading.Event()
        t = threading.Thread(target=flood, args=(c, acked, stop))
        t.start()
        time.sleep(1.0)
        t0 = time.monotonic()
        g.proc.send_signal(signal.SIGTERM)
        rc = g.proc.wait(timeout=10)
        took = time.monotonic() - t0
        stop.set()
        t.join()
        c.close()
        if rc != 0:
            fail(f"goniod exited with {rc}; stderr:\n" + g.log())
        if len(acked) < 50:
            fail(f"run {run}: only {len(acked)} writes acknowledged in 1 s")
        tare = persisted_tare(os.path.join(tmp, "state", "rudder.state.yaml"))
        # the last acknowledged write (as float32), or one sent after it whose answer was lost
        # in the exit
        if tare < acked[-1] - 1e-4 or tare > acked[-1] + 0.0015:
            fail(f"run {run}: the state file holds tare {tare}, the last acknowledged write was "
                 f"{acked[-1]} ({len(acked)} acknowledged)")
        # A bound, not the figure: the 0.5 s goal is measured in bench/README.md.
        if took > 2.0:
            fail(f"run {run}: goniod took {took:.3f} s to exit after SIGTERM")
        return len(acked), took
    finally:
        if g.proc.poll() is None:
            g.stop()
        g.cleanup()


def main():
    results = [one_run(r) for r in range(3)]
    print("ok: " + "; ".join(f"{n} writes acknowledged, all persisted, exit in {t * 1000:.0f} ms"
                            for n, t in results))


if __name__ == "__main__":
    main()
