"""pymodbus 3.x client against modbus_test_server on 127.0.0.1 (free port)."""

import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from modbus_harness import *  # noqa: E402,F401,F403

if __name__ == "__main__":
    require_pymodbus()
from pymodbus.client import ModbusTcpClient  # noqa: E402

DT = ModbusTcpClient.DATATYPE

AXIS0 = dict(seq=123456789012, counter=4000000001, angle=-123.4567, rate=12.625, sigma=0.0042,
             points=48, status=STATUS_OK)
AXIS1 = dict(seq=7, counter=8, angle=179.999, rate=-0.5, sigma=0.25, points=12,
             status=STATUS_NO_TARGET, valid=0)


def publish(srv, axis, m):
    srv.update(axis, m["seq"], m["counter"], m["angle"], m["rate"], m["sigma"], m["points"],
               m["status"], m.get("valid", 1), m.get("rate_valid", 1))


def client(srv):
    c = ModbusTcpClient("127.0.0.1", port=srv.port, timeout=2)
    assert c.connect(), "cannot connect to 127.0.0.1:%d" % srv.port
    return c


def check_block(c, regs, m, axis, low_first):
    word_order = "little" if low_first else "big"
    # pymodbus' own decoder and ours must agree with what update() was given.
    assert c.convert_from_registers(regs[ANGLE_F32:ANGLE_F32 + 2], DT.FLOAT32,
                                    word_order=word_order) == as_f32(m["angle"])
    assert f32(regs, ANGLE_F32, low_first) == as_f32(m["angle"])
    assert c.convert_from_registers(regs[ANGLE_MILLI_I32:ANGLE_MILLI_I32 + 2], DT.INT32,
                                    word_order=word_order) == round(m["angle"] * 1000)
    assert i32(regs, ANGLE_MILLI_I32, low_first) == round(m["angle"] * 1000)
    ok = m.get("valid", 1) and m["status"] & STATUS_OK
    rate = c.convert_from_registers(regs[RATE_F32:RATE_F32 + 2], DT.FLOAT32, word_order=word_order)
    if ok and m.get("rate_valid", 1):
        assert regs[RATE_VALID] == 1
        assert rate == as_f32(m["rate"]) and f32(regs, RATE_F32, low_first) == as_f32(m["rate"])
    else:  # no rate without an ok angle and a converged filter: NaN and the flag 0
        assert regs[RATE_VALID] == 0, regs[RATE_VALID]
        assert math.isnan(rate) and math.isnan(f32(regs, RATE_F32, low_first)), rate
    assert f32(regs, SIGMA_F32, low_first) == as_f32(m["sigma"])
    assert regs[POINTS] == m["points"]
    assert u32(regs, COUNTER_U32, low_first) == m["counter"]
    assert c.convert_from_registers(regs[COUNTER_U32:COUNTER_U32 + 2], DT.UINT32,
                                    word_order=word_order) == m["counter"]
    assert u64(regs, SEQUENCE_U64, low_first) == m["seq"]
    assert c.convert_from_registers(regs[SEQUENCE_U64:SEQUENCE_U64 + 4], DT.UINT64,
                                    word_order=word_order) == m["seq"]
    expected_status = m["status"] if m.get("valid", 1) else m["status"] & ~STATUS_OK
    assert regs[STATUS] == expected_status, (regs[STATUS], expected_status)
    assert regs[VALID] == (1 if expected_status & STATUS_OK else 0)
    assert regs[STALE] == 0
    assert u32(regs, AGE_MS_U32, low_first) < 1000
    wall_s = u64(regs, CAPTURE_WALL_US_U64, low_first) / 1e6
    assert abs(wall_s - time.time()) < 60
    assert regs[AXIS] == axis
    assert regs[DIRECTION] == 1 and regs[ENABLE] == 1 and regs[TARE_COMMAND] == 0


def read_all(c, fc, address, count):
    rr = (c.read_input_registers if fc == 4 else c.read_holding_registers)(
        address, count=count, device_id=1)
    assert not rr.isError(), rr
    return rr.registers


def every_register(word_order):
    low_first = word_order == "CDAB"
    with TestServer("--axes", 2, "--word-order", word_order) as srv:
        publish(srv, 0, AXIS0)
        publish(srv, 1, AXIS1)
        c = client(srv)
        try:
            for fc in (4, 3):
                both = read_all(c, fc, 0, 2 * STRIDE - (STRIDE - USED))  # 0 .. axis 1's last used
                check_block(c, both[:STRIDE], AXIS0, 0, low_first)
                check_block(c, both[STRIDE:], AXIS1, 1, low_first)
                assert all(r == 0 for r in both[USED:STRIDE]), "reserved registers read 0"
        finally:
            c.close()


def test_every_register_decodes_abcd():
    every_register("ABCD")


def test_every_register_decodes_cdab():
    every_register("CDAB")


def test_writes_arrive_as_commands_and_read_back():
    with TestServer("--axes", 2) as srv:
        c = client(srv)
        try:
            base = STRIDE  # axis 1
            assert not c.write_register(base + TARE_COMMAND, 1, device_id=1).isError()
            assert srv.command() == (1, "tare", 0.0)
            assert not c.write_register(base + DIRECTION, 0xFFFF, device_id=1).isError()
            assert srv.command() == (1, "direction", -1.0)
            regs = c.convert_to_registers(-3.5, DT.FLOAT32)
            assert not c.write_registers(base + TARE_OFFSET_F32, regs, device_id=1).isError()
            assert srv.command() == (1, "tare_offset", -3.5)
            assert not c.write_register(base + ENABLE, 0, device_id=1).isError()
            assert srv.command() == (1, "enable", 0.0)
            h = read_all(c, 3, base, USED)
            assert h[DIRECTION] == 0xFFFF
            assert f32(h, TARE_OFFSET_F32) == -3.5
            assert h[ENABLE] == 0
            assert h[COMMANDS_ACCEPTED] == 4
            i = read_all(c, 4, base, USED)  # mirrored read-only in the input registers
            assert i[DIRECTION] == 0xFFFF and i[ENABLE] == 0
            # A bad value is refused with exception 3 and queues nothing.
            rr = c.write_register(base + DIRECTION, 2, device_id=1)
            assert rr.isError() and rr.exception_code == 3, rr
            # The daemon's view of the settings wins once it reports them.
            srv.send("settings 1 10.25 1 1")
            h = read_all(c, 3, base, USED)
            assert f32(h, TARE_OFFSET_F32) == 10.25 and h[DIRECTION] == 1 and h[ENABLE] == 1
            assert srv.commands.empty()
        finally:
            c.close()


def test_unknown_rate_and_calibration_mismatch():
    """A rate the filter does not know yet (start, reload, jump) reads NaN with
    rate_valid 0 next to an ok angle; the moved-camera alarm (status bit 8)
    reads back and clears ok. Both word orders, both register kinds."""
    for word_order in ("ABCD", "CDAB"):
        low_first = word_order == "CDAB"
        with TestServer("--word-order", word_order) as srv:
            c = client(srv)
            try:
                m = dict(AXIS0, rate=0.0, rate_valid=0)
                publish(srv, 0, m)
                for fc in (4, 3):
                    regs = read_all(c, fc, 0, USED)
                    assert regs[VALID] == 1 and regs[STATUS] == STATUS_OK, regs[STATUS]
                    check_block(c, regs, m, 0, low_first)
                m = dict(AXIS0, status=STATUS_OK | STATUS_CALIBRATION_MISMATCH)
                publish(srv, 0, m)
                for fc in (4, 3):
                    regs = read_all(c, fc, 0, USED)
                    assert regs[STATUS] == STATUS_CALIBRATION_MISMATCH, hex(regs[STATUS])
                    assert regs[VALID] == 0 and regs[RATE_VALID] == 0
                    assert math.isnan(f32(regs, RATE_F32, low_first))
                publish(srv, 0, AXIS0)  # the alarm clears: ok and a rate again
                regs = read_all(c, 4, 0, USED)
                assert regs[STATUS] == STATUS_OK and regs[RATE_VALID] == 1
                assert f32(regs, RATE_F32, low_first) == as_f32(AXIS0["rate"])
            finally:
                c.close()


def test_nonexistent_register_is_an_exception_not_a_crash():
    with TestServer("--axes", 1) as srv:
        publish(srv, 0, AXIS0)
        c = client(srv)
        try:
            for fn in (c.read_input_registers, c.read_holding_registers):
                rr = fn(STRIDE, count=1, device_id=1)
                assert rr.isError() and rr.exception_code == 2, rr
                rr = fn(STRIDE - 1, count=2, device_id=1)  # straddles the end
                assert rr.isError() and rr.exception_code == 2, rr
            rr = c.write_register(ANGLE_F32, 1, device_id=1)  # read-only mirror
            assert rr.isError() and rr.exception_code == 2, rr
            rr = c.read_coils(0, count=1, device_id=1)
            assert rr.isError() and rr.exception_code == 1, rr
            regs = read_all(c, 4, 0, USED)  # still serving
            assert u32(regs, COUNTER_U32) == AXIS0["counter"]
            assert srv.proc.poll() is None
        finally:
            c.close()


def test_age_grows_after_updates_stop_and_status_says_stale():
    with TestServer("--stale-ms", 100) as srv:
        c = client(srv)
        try:
            regs = read_all(c, 4, 0, USED)  # nothing published yet
            assert regs[STALE] == 1 and u32(regs, AGE_MS_U32) == 0xFFFFFFFF
            publish(srv, 0, AXIS0)
            regs = read_all(c, 4, 0, USED)
            age0 = u32(regs, AGE_MS_U32)
            assert regs[STALE] == 0 and regs[STATUS] == STATUS_OK and age0 < 100
            assert regs[STALE_TIMEOUT_MS] == 100
            ages = []
            for _ in range(4):
                time.sleep(0.1)
                ages.append(u32(read_all(c, 4, 0, USED), AGE_MS_U32))
            assert all(b > a for a, b in zip(ages, ages[1:])), ages
            assert ages[-1] >= age0 + 380, (age0, ages)
            regs = read_all(c, 3, 0, USED)
            assert regs[STALE] == 1 and regs[VALID] == 0
            assert regs[STATUS] == STATUS_STALE, regs[STATUS]  # ok cleared, stale added
            # What the daemon publishes comes through: camera fault, not ok.
            publish(srv, 0, dict(AXIS0, status=STATUS_CAMERA_FAULT | STATUS_STALE, valid=0))
            regs = read_all(c, 4, 0, USED)
            assert regs[STATUS] == STATUS_CAMERA_FAULT | STATUS_STALE and regs[STALE] == 1
            publish(srv, 0, AXIS0)  # frames return
            regs = read_all(c, 4, 0, USED)
            assert regs[STATUS] == STATUS_OK and regs[STALE] == 0 and regs[VALID] == 1
        finally:
            c.close()


if __name__ == "__main__":
    run(globals())
