"""mbpoll (Debian package) against modbus_test_server on 127.0.0.1."""

import os
import re
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from modbus_harness import *  # noqa: E402,F401,F403

ANGLE = -123.457  # 6 significant digits: mbpoll prints floats with %g
RATE = 12.625
SIGMA = 0.0042


def mbpoll(port, *args, check=True):
    """One poll (-1), PDU addressing (-0); returns {reference: text}."""
    cmd = ["mbpoll", "-m", "tcp", "-p", str(port), "-a", "1", "-0", "-1", "-o", "2",
           *map(str, args)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=20)
    if check:
        assert p.returncode == 0, (cmd, p.stdout, p.stderr)
    values = dict((int(a), b) for a, b in re.findall(r"^\[(\d+)\]:\s+(\S+)", p.stdout, re.M))
    return p.returncode, values, p.stdout + p.stderr


def serve(word_order):
    srv = TestServer("--word-order", word_order, "--stale-ms", 60000)
    srv.update(0, 99, 4000000001, ANGLE, RATE, SIGMA, 48, STATUS_OK)
    return srv


def test_mbpoll_reads_big_endian_floats_with_B():
    with serve("ABCD") as srv:
        _, v, out = mbpoll(srv.port, "-t", "3:float", "-B", "-r", ANGLE_F32, "-c", 4, "127.0.0.1")
        assert float(v[ANGLE_F32]) == ANGLE, out
        assert float(v[RATE_F32]) == RATE, out
        assert float(v[SIGMA_F32]) == SIGMA, out
        _, v, out = mbpoll(srv.port, "-t", "4:int", "-B", "-r", ANGLE_MILLI_I32, "-c", 1, "127.0.0.1")
        assert int(v[ANGLE_MILLI_I32]) == round(ANGLE * 1000), out
        _, v, out = mbpoll(srv.port, "-t", "3", "-r", STATUS, "-c", 2, "127.0.0.1")
        assert int(v[STATUS]) == STATUS_OK and int(v[POINTS]) == 48, out


def test_mbpoll_without_B_reads_the_cdab_config():
    with serve("CDAB") as srv:
        _, v, out = mbpoll(srv.port, "-t", "4:float", "-r", ANGLE_F32, "-c", 1, "127.0.0.1")
        assert float(v[ANGLE_F32]) == ANGLE, out
        _, v, out = mbpoll(srv.port, "-t", "3:int", "-r", COUNTER_U32, "-c", 1, "127.0.0.1")
        assert int(v[COUNTER_U32]) & 0xFFFFFFFF == 4000000001, out


def test_mbpoll_writes_tare_and_direction():
    with serve("ABCD") as srv:
        mbpoll(srv.port, "-t", "4", "-r", TARE_COMMAND, "127.0.0.1", "1")
        assert srv.command() == (0, "tare", 0.0)
        # mbpoll takes 16-bit values unsigned: 65535 is int16 -1.
        mbpoll(srv.port, "-t", "4", "-r", DIRECTION, "127.0.0.1", "65535")
        assert srv.command() == (0, "direction", -1.0)
        _, v, out = mbpoll(srv.port, "-t", "4", "-r", DIRECTION, "127.0.0.1")
        assert int(v[DIRECTION]) in (-1, 65535), out


def test_mbpoll_reads_an_unknown_rate_and_the_mismatch_bit():
    with serve("ABCD") as srv:
        srv.update(0, 100, 4000000002, ANGLE, 0.0, SIGMA, 48, STATUS_OK, 1, 0)  # rate not known
        _, v, out = mbpoll(srv.port, "-t", "3:float", "-B", "-r", ANGLE_F32, "-c", 3, "127.0.0.1")
        assert float(v[ANGLE_F32]) == ANGLE, out
        assert v[RATE_F32].lower() in ("nan", "-nan"), out
        _, v, out = mbpoll(srv.port, "-t", "3", "-r", VALID, "-c", 1, "127.0.0.1")
        assert int(v[VALID]) == 1, out
        _, v, out = mbpoll(srv.port, "-t", "3", "-r", RATE_VALID, "-c", 1, "127.0.0.1")
        assert int(v[RATE_VALID]) == 0, out
        srv.update(0, 101, 4000000003, ANGLE, RATE, SIGMA, 48,
                   STATUS_OK | STATUS_CALIBRATION_MISMATCH, 1, 1)
        _, v, out = mbpoll(srv.port, "-t", "3", "-r", STATUS, "-c", 1, "127.0.0.1")
        assert int(v[STATUS]) == STATUS_CALIBRATION_MISMATCH, out  # bit 8 set, ok cleared


def test_mbpoll_beyond_the_map_reports_illegal_address():
    with serve("ABCD") as srv:
        rc, _, out = mbpoll(srv.port, "-t", "3", "-r", STRIDE, "127.0.0.1", check=False)
        assert rc != 0 and "Illegal data address" in out, out
        _, v, out = mbpoll(srv.port, "-t", "3", "-r", AXIS, "127.0.0.1")  # still serving
        assert int(v[AXIS]) == 0, out


if __name__ == "__main__":
    if shutil.which("mbpoll") is None:
        fail_missing_peer("mbpoll is not installed (apt-get install mbpoll)")
    run(globals())
