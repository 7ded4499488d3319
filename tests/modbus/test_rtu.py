"""RTU server on one end of a socat pty pair, pymodbus RTU client on the other
(8N1: pyserial cannot set even parity on a pty)."""

import os
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from modbus_harness import *  # noqa: E402,F401,F403

if __name__ == "__main__":
    require_pymodbus(serial=True)
from pymodbus.client import ModbusSerialClient  # noqa: E402
from pymodbus.exceptions import ModbusIOException  # noqa: E402

BAUD = 38400
UNIT = 17


class PtyPair:
    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="gonio-rtu-")
        self.server_end = os.path.join(self.dir, "server")
        self.client_end = os.path.join(self.dir, "client")
        self.open()

    def open(self):
        self.proc = subprocess.Popen(
            ["socat", "pty,raw,echo=0,link=" + self.server_end,
             "pty,raw,echo=0,link=" + self.client_end],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 5
        while not (os.path.exists(self.server_end) and os.path.exists(self.client_end)):
            assert time.monotonic() < deadline, "socat made no pty pair"
            time.sleep(0.02)

    def unplug(self):
        self.proc.terminate()
        self.proc.wait()
        for p in (self.server_end, self.client_end):
            if os.path.lexists(p):
                os.unlink(p)

    def close(self):
        self.unplug()
        shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def rtu_server(pty, *extra):
    return TestServer("--transport", "rtu", "--device", pty.server_end, "--baud", BAUD,
                      "--parity", "N", "--unit-id", UNIT, "--axes", 2, "--stale-ms", 60000, *extra)


def rtu_client(pty):
    c = ModbusSerialClient(pty.client_end, baudrate=BAUD, bytesize=8, parity="N", stopbits=1,
                           timeout=1, retries=0)
    assert c.connect()
    return c


def test_rtu_client_reads_the_same_registers():
    with PtyPair() as pty, rtu_server(pty) as srv:
        srv.update(1, 123456789012, 4000000001, -45.678, 3.25, 0.004, 40, STATUS_OK)
        c = rtu_client(pty)
        try:
            for fn in (c.read_input_registers, c.read_holding_registers):
                rr = fn(STRIDE, count=USED, device_id=UNIT)
                assert not rr.isError(), rr
                r = rr.registers
                assert f32(r, ANGLE_F32) == as_f32(-45.678)
                assert c.convert_from_registers(r[0:2], c.DATATYPE.FLOAT32) == as_f32(-45.678)
                assert i32(r, ANGLE_MILLI_I32) == -45678
                assert f32(r, RATE_F32) == 3.25
                assert u32(r, COUNTER_U32) == 4000000001
                assert u64(r, SEQUENCE_U64) == 123456789012
                assert r[STATUS] == STATUS_OK and r[POINTS] == 40 and r[AXIS] == 1
        finally:
            c.close()


def test_rtu_writes_arrive_and_bad_reads_get_exceptions():
    with PtyPair() as pty, rtu_server(pty) as srv:
        c = rtu_client(pty)
        try:
            assert not c.write_register(TARE_COMMAND, 1, device_id=UNIT).isError()
            assert srv.command() == (0, "tare", 0.0)
            regs = c.convert_to_registers(1.5, c.DATATYPE.FLOAT32)
            assert not c.write_registers(TARE_OFFSET_F32, regs, device_id=UNIT).isError()
            assert srv.command() == (0, "tare_offset", 1.5)
            rr = c.read_input_registers(2 * STRIDE, count=1, device_id=UNIT)
            assert rr.isError() and rr.exception_code == 2, rr
            # Another unit id on the line is not answered (the client times out).
            try:
                rr = c.read_input_registers(0, count=1, device_id=UNIT + 1)
                assert rr.isError(), rr
            except ModbusIOException:
                pass  # no response: right
            # A broadcast write applies and is not answered.
            c.write_register(DIRECTION, 0xFFFF, device_id=0, no_response_expected=True)
            assert srv.command() == (0, "direction", -1.0)
            rr = c.read_holding_registers(0, count=USED, device_id=UNIT)
            assert not rr.isError(), rr
            assert rr.registers[DIRECTION] == 0xFFFF
            assert f32(rr.registers, TARE_OFFSET_F32) == 1.5
        finally:
            c.close()


def test_rtu_garbage_on_the_line_is_survived():
    with PtyPair() as pty, rtu_server(pty) as srv:
        srv.update(0, 1, 2, 5.5, 0, 0, 10, STATUS_OK)
        with open(pty.client_end, "wb", buffering=0) as raw:
            raw.write(bytes(range(256)) * 2)
        time.sleep(0.3)
        c = rtu_client(pty)
        try:
            ok = False
            for _ in range(3):  # the first request may land behind leftover garbage
                rr = c.read_input_registers(0, count=2, device_id=UNIT)
                if not rr.isError():
                    ok = f32(rr.registers, 0) == 5.5
                    break
            assert ok, "server did not recover from garbage"
            assert int(srv.stats()["rtu_errors"]) >= 1
        finally:
            c.close()


def test_rtu_device_lost_and_back_is_reopened():
    with PtyPair() as pty, rtu_server(pty) as srv:
        srv.update(0, 1, 2, 7.25, 0, 0, 10, STATUS_OK)
        c = rtu_client(pty)
        assert f32(c.read_input_registers(0, count=2, device_id=UNIT).registers, 0) == 7.25
        c.close()
        pty.unplug()  # the adapter is pulled
        time.sleep(0.5)
        assert srv.proc.poll() is None, "server died with its device"
        pty.open()  # and plugged back in
        deadline = time.monotonic() + 5
        value = None
        while value is None and time.monotonic() < deadline:
            c = rtu_client(pty)
            try:
                rr = c.read_input_registers(0, count=2, device_id=UNIT)
                if not rr.isError():
                    value = f32(rr.registers, 0)
            except ModbusIOException:
                pass
            finally:
                c.close()
        assert value == 7.25, "not served again after the device came back"


if __name__ == "__main__":
    if shutil.which("socat") is None:
        fail_missing_peer("socat is not installed (apt-get install socat)")
    run(globals())
