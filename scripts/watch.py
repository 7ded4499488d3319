#!/usr/bin/env python3
"""Live angles from goniod's Modbus TCP server (config/modbus-map.md).

  scripts/watch.py [--host 127.0.0.1] [--port 1502] [--axes 1] [--seconds 0 (forever)] [--interval 0.2]
"""
import argparse
import sys
import logging
import time

try:
    from pymodbus.client import ModbusTcpClient
except ImportError:
    sys.exit("watch: pymodbus is missing (scripts/install-deps.sh installs it)")

logging.getLogger("pymodbus").setLevel(logging.CRITICAL)
STATUS = ["ok", "no_target", "ineligible", "calibration_missing", "camera_fault", "stale", "uncertain", "disabled"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=1502)
    ap.add_argument("--axes", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=0.0)
    ap.add_argument("--interval", type=float, default=0.2)
    a = ap.parse_args()
    c = ModbusTcpClient(a.host, port=a.port, timeout=1)
    end = time.monotonic() + a.seconds if a.seconds > 0 else None
    connected = False
    while end is None or time.monotonic() < end:
        if not connected:
            connected = c.connect()
            if not connected:
                print(f"watch: no Modbus server at {a.host}:{a.port} yet", file=sys.stderr)
                time.sleep(0.5)
                continue
        line = []
        for axis in range(a.axes):
            rr = c.read_input_registers(axis * 64, count=26, device_id=1)
            if rr.isError():
                line.append(f"axis {axis}: read error {rr}")
                continue
            r = rr.registers
            f = lambda k: c.convert_from_registers(r[k:k + 2], c.DATATYPE.FLOAT32, word_order="big")
            age = c.convert_from_registers(r[16:18], c.DATATYPE.UINT32, word_order="big")
            bits = [n for i, n in enumerate(STATUS) if r[8] >> i & 1] or ["-"]
            angle = f"{f(0):+9.4f} deg" if r[19] else "    ---    "
            line.append(f"axis {axis}: {angle}  rate {f(4):+8.3f} deg/s  sigma {f(6):.4f}  "
                        f"points {r[9]:3d}  age {age:5d} ms  {','.join(bits)}")
        print(" | ".join(line), flush=True)
        time.sleep(a.interval)
    c.close()


if __name__ == "__main__":
    main()
