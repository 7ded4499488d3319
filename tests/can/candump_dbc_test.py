#!/usr/bin/env python3
"""A candump log written by the real CandumpLogWriter, decoded by cantools
with the shipped config/gonio.dbc: every signal of every frame must equal what
the encoder was given (quantised as the DBC says), and can-utils' log2asc must
parse every line. Also the same for 29-bit ids with a DBC from gonio-can-dbc.

usage: candump_dbc_test.py HELPER DBC GONIO_CAN_DBC
"""
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

try:
    import cantools
except ImportError:
    print("FAIL: python module cantools missing (pip install cantools; Debian 12 has no package)")
    sys.exit(1)

LINE = re.compile(r"^\((\d{10})\.(\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#((?:[0-9A-F]{2}){0,8})$")
FAULTS = 0x1FE  # NoTarget .. Disabled, CalibrationMismatch
NAMES = ["Ok", "NoTarget", "Ineligible", "CalibrationMissing", "CameraFault", "Stale",
         "Uncertain", "Disabled"]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def round_half_away(x):
    return math.floor(x + 0.5) if x >= 0 else -math.floor(-x + 0.5)


def finite(v):
    return isinstance(v, (int, float)) and math.isfinite(v)


def expected_angle_raw(a):
    if not finite(a):
        return None
    raw = round_half_away(math.fmod(a, 360.0) / 1e-4)
    if raw > 1800000:
        raw -= 3600000
    if raw <= -1800000:
        raw += 3600000
    return raw


def decode_group(db, tag, extended, m, group):
    """{kind: (message name, values, values with choices)} of one publish."""
    decoded = {}
    for line in group:
        g = LINE.match(line)
        check(g is not None, f"{tag}: line not in candump log format: {line!r}")
        if not g:
            continue
        sec, usec, iface, hexid, data = g.groups()
        check(iface == "can0", f"{tag}: interface {iface}")
        t_line_us = (m["t_result_mono_ns"] + 1765600000000000000) // 1000
        check(int(sec) * 1000000 + int(usec) == t_line_us, f"{tag}: timestamp of {line}")
        check((len(hexid) == 8) == extended, f"{tag}: id width of {line}")
        fid = int(hexid, 16)
        msg = db.get_message_by_frame_id(fid)
        check(msg.is_extended_frame == extended, f"{tag}: {msg.name} id width in DBC")
        payload = bytes.fromhex(data)
        check(len(payload) == msg.length, f"{tag}: {msg.name} DLC {len(payload)}")
        decoded[msg.name.split("_")[-1]] = (msg.name, db.decode_message(fid, payload, decode_choices=False),
                                           db.decode_message(fid, payload, decode_choices=True))
    return decoded


def check_angle_frame(ctx, m, a, a_named):
    """ANGLE: the angle, every status bit by name, points. Returns whether Ok is due."""
    raw = expected_angle_raw(m["angle_deg"])
    if raw is None:
        check(str(a_named["Angle"]) == "Invalid", f"{ctx}: NaN angle decodes as {a_named['Angle']}")
    else:
        check(abs(a["Angle"] - raw * 1e-4) < 1e-9, f"{ctx}: Angle {a['Angle']} != {raw * 1e-4}")
        wrapped = math.remainder(m["angle_deg"], 360.0)
        err = abs(math.remainder(a["Angle"] - wrapped, 360.0))
        check(err <= 0.5e-4 + 1e-9, f"{ctx}: Angle {a['Angle']} off the input by {err}")
        check(-180 < a["Angle"] <= 180, f"{ctx}: Angle {a['Angle']} outside (-180, 180]")
    ok = bool(m["status"] & 1) and m["valid"] and raw is not None and not (m["status"] & FAULTS)
    want_status = (m["status"] & ~1) | (1 if ok else 0)
    for bit, nm in enumerate(NAMES):
        check(a[nm] == (want_status >> bit) & 1, f"{ctx}: {nm} = {a[nm]}")
    check(a["CalibrationMismatch"] == (m["status"] >> 8) & 1, f"{ctx}: CalibrationMismatch")
    check(a["StatusReserved"] == 0, f"{ctx}: StatusReserved")
    check(a["Points"] == min(m["points"], 255), f"{ctx}: Points {a['Points']}")
    return ok


def check_rate_frame(ctx, m, ok, r, r_named):
    """RATE: "Invalid" unless the rate is finite, known and of an ok angle."""
    rate = m["rate_deg_s"]
    if not finite(rate) or not ok or not m["rate_valid"]:
        check(str(r_named["Rate"]) == "Invalid",
              f"{ctx}: a rate that is not finite, not known or of an angle not ok decodes as "
              f"{r_named['Rate']}")
    else:
        want = max(-8388607, min(8388607, round_half_away(rate / 1e-3))) * 1e-3
        check(abs(r["Rate"] - want) < 1e-9, f"{ctx}: Rate {r['Rate']} != {want}")
    s = m["sigma_deg"]
    want_sigma = 65535 if (not finite(s) or s < 0) else min(65535, round_half_away(s / 1e-4))
    check(abs(r["Sigma"] - want_sigma * 1e-4) < 1e-9, f"{ctx}: Sigma {r['Sigma']}")
    lat = max(0, min(65535, (m["t_result_mono_ns"] - m["t_capture_mono_ns"] + 5000) // 10000))
    check(abs(r["Latency"] - lat * 0.01) < 1e-9, f"{ctx}: Latency {r['Latency']} != {lat * 0.01}")


def check_rate_sigma_frame(ctx, m, ok, s, s_named):
    """RATESIGMA: the rate's 1-sigma; "Unknown" whenever the rate is Invalid."""
    sg = m["rate_sigma_deg_s"]
    rate_ok = finite(m["rate_deg_s"]) and ok and m["rate_valid"]
    if not rate_ok or not finite(sg) or sg < 0 or round_half_away(sg / 1e-3) >= 65535:
        check(str(s_named["RateSigma"]) == "Unknown", f"{ctx}: RateSigma {s_named['RateSigma']}")
    else:
        want = round_half_away(sg / 1e-3) * 1e-3
        check(abs(s["RateSigma"] - want) < 1e-9, f"{ctx}: RateSigma {s['RateSigma']} != {want}")
    check(s["Reserved"] == 0, f"{ctx}: RATESIGMA Reserved {s['Reserved']}")


def check_measurements(db, tag, extended, ms, lines, per):
    mismatch_seen = unknown_rate_next_to_ok = 0
    for i, m in enumerate(ms):
        decoded = decode_group(db, tag, extended, m, lines[per * i: per * i + per])
        kinds = {"ANGLE", "RATE", "TIME", "RATESIGMA"}
        check(set(decoded) == kinds, f"{tag}: frames of measurement {i}: {sorted(decoded)}")
        if set(decoded) != kinds:
            continue
        axis = m["axis"]
        for kind, (name, _, _) in decoded.items():
            check(name == f"GONIO_A{axis}_{kind}", f"{tag}: measurement {i} of axis {axis} went out as {name}")
        _, a, a_named = decoded["ANGLE"]
        _, r, r_named = decoded["RATE"]
        _, t, _ = decoded["TIME"]
        _, s, s_named = decoded["RATESIGMA"]
        ctx = f"{tag} measurement {i} {m}"
        ok = check_angle_frame(ctx, m, a, a_named)
        check_rate_frame(ctx, m, ok, r, r_named)
        check_rate_sigma_frame(ctx, m, ok, s, s_named)
        for sig in (a, r, t, s):
            check(sig["Counter"] == m["counter"] % 256, f"{ctx}: Counter {sig['Counter']}")
        check(t["CaptureTime"] == m["t_capture_wall_ns"] // 1000, f"{ctx}: CaptureTime {t['CaptureTime']}")
        mismatch_seen += a["CalibrationMismatch"] == 1
        unknown_rate_next_to_ok += ok and not m["rate_valid"] and a["Ok"] == 1
    # The edges are in the log, not just allowed by it.
    check(mismatch_seen == 2, f"{tag}: {mismatch_seen} frames decoded with CalibrationMismatch, want 2")
    check(unknown_rate_next_to_ok == 1,
          f"{tag}: {unknown_rate_next_to_ok} Ok frames with an Invalid rate (rate not known), want 1")


def check_commands(db, tag, cmds, lines):
    """The DBC's CMD messages decode what encodeCommand() wrote."""
    for c, line in zip(cmds, lines):
        g = LINE.match(line)
        check(g is not None, f"{tag}: command line {line!r}")
        if not g:
            continue
        fid, payload = int(g.group(4), 16), bytes.fromhex(g.group(5))
        msg = db.get_message_by_frame_id(fid)
        check(msg.name == f"GONIO_A{c['axis']}_CMD", f"{tag}: command {c} went out as {msg.name}")
        d = db.decode_message(fid, payload, decode_choices=False)
        check(d["Code"] == c["code"], f"{tag}: command {c}: Code {d['Code']}")
        check(d["CodeCheck"] == (~c["code"]) & 0xFF, f"{tag}: command {c}: CodeCheck {d['CodeCheck']}")
        check(abs(d["RefAngle"] - c["reference_deg"]) < 0.5e-4, f"{tag}: command {c}: RefAngle {d['RefAngle']}")
        named = db.decode_message(fid, payload, decode_choices=True)
        want = {1: "Tare", 2: "ClearTare", 3: "Enable", 4: "Disable"}[c["code"]]
        check(str(named["Code"]) == want, f"{tag}: command {c}: Code named {named['Code']}")
        # ... and cantools' encoding of the same command is byte for byte the frame.
        enc = db.encode_message(fid, {"Code": c["code"], "CodeCheck": (~c["code"]) & 0xFF,
                                      "RefAngle": c["reference_deg"]})
        check(enc == payload, f"{tag}: cantools encodes {c} as {enc.hex()} not {payload.hex()}")


def check_tools(tag, extended, log, lines, dbc_path, ms):
    # can-utils parses the file: one ASC frame line per log line, same ids.
    asc = subprocess.run(["log2asc", "-I", log, "can0"], check=True, capture_output=True, text=True).stdout
    frames = [l.split() for l in asc.splitlines() if re.match(r"^\s+\d+\.\d+ 1 ", l)]
    check(len(frames) == len(lines), f"{tag}: log2asc gave {len(frames)} frames for {len(lines)} lines")
    for l, f in zip(lines, frames):
        hexid, data = LINE.match(l).groups()[3:5]
        want_id = f"{int(hexid, 16):X}" + ("x" if extended else "")
        check(f[2] == want_id and "".join(f[6:]) == data, f"{tag}: log2asc line {f} for {l}")

    # cantools' own command line reads the candump log too.
    dec = subprocess.run([sys.executable, "-m", "cantools", "decode", "--single-line", dbc_path],
                         input=open(log).read(), check=True, capture_output=True, text=True).stdout
    check(dec.count("GONIO_A0_ANGLE(") == sum(1 for m in ms if m["axis"] == 0),
          f"{tag}: cantools decode found {dec.count('GONIO_A0_ANGLE(')} GONIO_A0_ANGLE frames")


def run(helper, dbc_path, extended, workdir):
    log = os.path.join(workdir, "ext.log" if extended else "std.log")
    args = [helper, log] + (["--extended"] if extended else [])
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    rows = [json.loads(l) for l in out.splitlines()]
    ms = [r for r in rows if "command" not in r]
    cmds = [r["command"] for r in rows if "command" in r]
    db = cantools.database.load_file(dbc_path)  # strict: overlapping/oversized signals refused
    lines = open(log).read().splitlines()
    per = 4  # ANGLE, RATE, TIME, RATESIGMA
    check(len(lines) == per * len(ms) + len(cmds), f"{len(lines)} lines for {len(ms)} measurements")
    check(len(cmds) > 0, "no command frames")
    tag = "ext" if extended else "std"
    check_measurements(db, tag, extended, ms, lines, per)
    check_commands(db, tag, cmds, lines[per * len(ms):])
    check_tools(tag, extended, log, lines, dbc_path, ms)
    return len(ms), len(lines), len(cmds)


def main():
    helper, dbc, dbc_tool = sys.argv[1:4]
    if shutil.which("log2asc") is None:
        print("FAIL: log2asc missing (Debian package can-utils)")
        return 1
    workdir = tempfile.mkdtemp(prefix="gonio-can-dbc.")
    try:
        n, lines, c1 = run(helper, dbc, False, workdir)
        ext_dbc = os.path.join(workdir, "ext.dbc")
        with open(ext_dbc, "w") as f:
            subprocess.run([dbc_tool, "--extended", "--base-id", "0x18FF1000"], check=True, stdout=f)
        n2, lines2, c2 = run(helper, ext_dbc, True, workdir)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    for f in failures[:30]:
        print("FAIL:", f)
    if failures:
        print(f"{len(failures)} failures")
        return 1
    print(f"ok: {n} measurements + {c1} commands / {lines} frames (11-bit) and {n2} + {c2} / {lines2} "
          f"(29-bit) decoded by cantools {cantools.__version__} equal to the encoder input; "
          f"log2asc parsed every line")
    return 0


if __name__ == "__main__":
    sys.exit(main())
