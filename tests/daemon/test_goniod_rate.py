"""End to end: the rate says when it is not known (issue 6, finding 5).

goniod runs on the synthetic camera with a `steps` trajectory (angles held for
HOLD_S, then a jump of 12-24 deg), gets a SIGHUP mid-hold, and is stopped. The
rate filter has no rate at start, after the reload and after every jump; the
first two ok answers after each of these must carry the "rate invalid" value
on CAN (cantools, config/gonio.dbc: Rate = "Invalid") and on Modbus (pymodbus:
rate_valid = 0, rate NaN), and every other ok answer a known rate (on a hold:
near 0 deg/s, the true rate, within a few of its published 1-sigma). The
rate's sigma (issue 12) goes out beside it: RATESIGMA on CAN ("Unknown" with
an invalid rate), input registers 28-29 on Modbus (NaN with an invalid rate)
and the session log's rate_sigma_deg_s. The session log says which answer is
which; CAN and Modbus must agree with it frame by frame."""
import math
import os
import shutil
import signal
import sys
import tempfile
import threading
import time

import cantools
from pymodbus.client import ModbusTcpClient

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import (DBC, Goniod, config_text, fail, free_port, read_candump,
                            read_session)

STEPS = [-12.0, 12.0, 0.0]
HOLD_S = 2.0
FPS = 15
UNKNOWN_AFTER_EVENT = 2  # RateFilterOptions::min_updates - 1: answers without a rate
FAULT_BITS = 0x1FE  # NoTarget .. Disabled, CalibrationMismatch
RATE_VALID_REG = 27
RATE_SIGMA_REG = 28  # float32, 2 registers


def config(tmp, port):
    steps = ", ".join(f"{a:g}" for a in STEPS)
    return config_text(tmp, port, fps=FPS, stale_ms=1000,
                       trajectory=f"{{kind: steps, step_angles_deg: [{steps}], hold_s: {HOLD_S}}}")


def poll_modbus(port, stop, samples):
    """Reads axis 0's block as fast as it answers (each frame lives ~67 ms)."""
    c = ModbusTcpClient("127.0.0.1", port=port, timeout=1)
    while not stop.is_set() and not c.connect():  # from before goniod serves: see its first answers
        time.sleep(0.01)
    while not stop.is_set():
        rr = c.read_input_registers(0, count=RATE_SIGMA_REG + 2, device_id=1)
        if not rr.isError():
            r = rr.registers
            samples.append({
                "counter": c.convert_from_registers(r[10:12], c.DATATYPE.UINT32, word_order="big"),
                "rate": c.convert_from_registers(r[4:6], c.DATATYPE.FLOAT32, word_order="big"),
                "status": r[8], "stale": r[18], "valid": r[19], "rate_valid": r[RATE_VALID_REG],
                "rate_sigma": c.convert_from_registers(r[RATE_SIGMA_REG:RATE_SIGMA_REG + 2],
                                                       c.DATATYPE.FLOAT32, word_order="big")})
        time.sleep(0.004)
    c.close()


def sleep_to_mid_hold():
    """Waits until the trajectory (epoch time origin) is halfway through a hold."""
    phase = time.time() % HOLD_S
    time.sleep((HOLD_S / 2 - phase) % HOLD_S)


def run_goniod(tmp, port):
    g = Goniod(config(tmp, port), tmp=tmp)
    samples, stop = [], threading.Event()
    poller = threading.Thread(target=poll_modbus, args=(port, stop, samples))
    try:
        poller.start()
        if not g.read_notify("READY=1", timeout=20):
            fail("no READY=1 from goniod; stderr:\n" + g.log())
        time.sleep(2 * HOLD_S + 0.5)  # start and at least two jumps
        sleep_to_mid_hold()
        t_hup = time.time()
        g.signal(signal.SIGHUP)
        if not g.read_notify("READY=1", timeout=10):
            fail("no READY=1 after SIGHUP")
        time.sleep(HOLD_S / 2 - 0.2)  # the rest of the hold: no jump near the reload
    finally:
        stop.set()
        if poller.is_alive():
            poller.join()
        rc = g.stop()
    if rc != 0:
        fail(f"goniod exited with {rc}; stderr:\n" + g.log())
    if "calibration reloaded" not in g.log():
        fail("goniod did not reload the calibration on SIGHUP:\n" + g.log())
    return t_hup, samples


def is_ok(row):
    return row["valid"] and row["status"] & 1 and not row["status"] & FAULT_BITS


def events(rows, ok_rows, t_hup):
    """Positions in ok_rows where the filter must restart: start, each jump of
    the truth, and the reload (found as the first unknown rate after SIGHUP)."""
    pos_of = {id(r): k for k, r in enumerate(ok_rows)}
    found = {"start": [0], "jump": [], "reload": []}
    for i in range(1, len(rows)):
        a, b = rows[i - 1]["truth"], rows[i]["truth"]
        if not math.isnan(a) and not math.isnan(b) and a != b:
            nxt = next((pos_of[id(r)] for r in rows[i:] if id(r) in pos_of), None)
            if nxt is not None:
                found["jump"].append(nxt)
    # Frames queued before the signal (2 buffered at 15 fps) may meet the new calibration.
    after = [k for k, r in enumerate(ok_rows) if r["t_wall"] >= t_hup - 0.3 and not r["rate_valid"]]
    if not after:
        fail("no ok answer with an unknown rate after the SIGHUP reload")
    found["reload"].append(after[0])
    if ok_rows[after[0]]["t_wall"] > t_hup + 1.0:
        fail(f"the rate became unknown {ok_rows[after[0]]['t_wall'] - t_hup:.2f} s after SIGHUP")
    return found


def expected_unknown(n_ok, found):
    """Per ok answer: True (rate unknown), False (known) or None (not checked:
    an event within the settling of another, where either may restart it)."""
    starts = sorted(k for ks in found.values() for k in ks)
    want = [False] * n_ok
    for a in starts:
        for k in range(a, min(a + UNKNOWN_AFTER_EVENT, n_ok)):
            want[k] = True
    for a, b in zip(starts, starts[1:]):
        if b - a <= UNKNOWN_AFTER_EVENT + 1:  # b may restart the filter at b or one later
            for k in range(a, min(b + UNKNOWN_AFTER_EVENT + 1, n_ok)):
                want[k] = None
    return want


def check_session(ok_rows, found, want):
    for k, (r, w) in enumerate(zip(ok_rows, want)):
        if w is None:
            continue
        if (not r["rate_valid"]) != w:
            fail(f"ok answer {k} (counter {r['counter']}, truth {r['truth']}): rate "
                 f"{'unknown' if w else 'known'} expected, session says rate_valid={r['rate_valid']}; "
                 f"events {found}")
        # The true rate on a hold is 0. Right after a (re)start the rate comes
        # from three answers and says so with a larger sigma.
        if r["rate_valid"] and abs(r["rate"]) > max(0.5, 4 * r["rate_sigma"]):
            fail(f"ok answer {k} on a hold has a rate of {r['rate']} deg/s (sigma {r['rate_sigma']})")
        if r["rate_valid"] and not 0 < r["rate_sigma"] < 5:
            fail(f"ok answer {k}: a known rate with a rate sigma of {r['rate_sigma']} deg/s")
        if not r["rate_valid"] and not math.isnan(r["rate_sigma"]):
            fail(f"ok answer {k}: an unknown rate with a rate sigma of {r['rate_sigma']} deg/s")
    # The truth on a hold is 0 deg/s: the published sigma must cover the error
    # (RMS(error / sigma) at most 1.5; the bench finds 0.4-0.7 on holds).
    z = [r["rate"] / r["rate_sigma"] for r in ok_rows if r["rate_valid"]]
    rms_z = math.sqrt(sum(v * v for v in z) / max(1, len(z)))
    if not z or rms_z > 1.5:
        fail(f"RMS(rate error / rate sigma) on holds is {rms_z:.2f} over {len(z)} answers")
    # Events checked in full (not within the settling of another: the start may
    # meet a jump): the reload and at least two of the start and the jumps.
    full = {kind: sum(1 for k in ks if all(want[j] for j in range(k, k + UNKNOWN_AFTER_EVENT)))
            for kind, ks in found.items()}
    if full["reload"] != 1 or full["start"] + full["jump"] < 2:
        fail(f"too few events checked in full: {full} of {found}")
    return sum(1 for w in want if w)


def check_can(tmp, rows):
    """Every publish is ANGLE, RATE, TIME, RATESIGMA in the session log's order."""
    db = cantools.database.load_file(DBC)
    frames = read_candump(os.path.join(tmp, "can.log"))
    per = 4
    if len(frames) != per * len(rows):
        fail(f"{len(frames)} CAN frames for {len(rows)} session rows")
    unknown_seen = 0
    for i, r in enumerate(rows):
        dec = {}
        for _, fid, data in frames[per * i:per * i + per]:
            msg = db.get_message_by_frame_id(fid)
            dec[msg.name] = msg.decode(data, decode_choices=True)
        a, rate, sig = dec["GONIO_A0_ANGLE"], dec["GONIO_A0_RATE"], dec["GONIO_A0_RATESIGMA"]
        if a["Counter"] != r["counter"] % 256 or rate["Counter"] != r["counter"] % 256:
            fail(f"CAN publish {i} has counter {a['Counter']}, the session row {r['counter']}")
        ok = is_ok(r)
        if a["Ok"] != (1 if ok else 0):
            fail(f"CAN Ok {a['Ok']} for session row {r}")
        if ok and r["rate_valid"]:
            if str(rate["Rate"]) == "Invalid" or abs(rate["Rate"] - r["rate"]) > 0.0005 + 1e-6:
                fail(f"CAN Rate {rate['Rate']} for a known rate of {r['rate']} (counter {r['counter']})")
            if str(sig["RateSigma"]) == "Unknown" or abs(sig["RateSigma"] - r["rate_sigma"]) > 0.0005 + 1e-6:
                fail(f"CAN RateSigma {sig['RateSigma']} for a rate sigma of {r['rate_sigma']}")
        else:
            if str(rate["Rate"]) != "Invalid":
                fail(f"CAN Rate {rate['Rate']} for an unknown rate (counter {r['counter']}, ok {ok})")
            if str(sig["RateSigma"]) != "Unknown":
                fail(f"CAN RateSigma {sig['RateSigma']} for an unknown rate (counter {r['counter']})")
            unknown_seen += ok
    return unknown_seen


def check_modbus(samples, rows, ok_rows, found, want):
    by_counter = {}
    for r in rows:  # a stale re-announcement repeats the counter of the answer it follows
        by_counter.setdefault(r["counter"], r)
    unknown_counters = {r["counter"] for r in ok_rows if not r["rate_valid"]}
    seen_unknown, known = set(), 0
    for s in samples:
        r = by_counter.get(s["counter"])
        if r is None:
            continue  # before the first publish
        rate_ok = is_ok(r) and r["rate_valid"] and not s["stale"]
        if s["rate_valid"] != (1 if rate_ok else 0):
            fail(f"Modbus rate_valid {s['rate_valid']} for session row {r} (sample {s})")
        if rate_ok:
            known += 1
            if abs(s["rate"] - r["rate"]) > 1e-4:
                fail(f"Modbus rate {s['rate']} for a known rate of {r['rate']}")
            if abs(s["rate_sigma"] - r["rate_sigma"]) > 1e-4:
                fail(f"Modbus rate sigma {s['rate_sigma']} for a rate sigma of {r['rate_sigma']}")
        elif not math.isnan(s["rate"]) or not math.isnan(s["rate_sigma"]):
            fail(f"Modbus rate {s['rate']} / sigma {s['rate_sigma']} (not NaN) for an unknown rate "
                 f"(sample {s})")
        if s["counter"] in unknown_counters and s["valid"] == 1:
            seen_unknown.add(s["counter"])
    if known < 20:
        fail(f"only {known} Modbus reads of a known rate out of {len(samples)}")
    # Each event's unknown answers were seen on Modbus next to a valid angle
    # (those checked in full: see check_session).
    for kind, ks in found.items():
        for k in ks:
            span = range(k, min(k + UNKNOWN_AFTER_EVENT, len(ok_rows)))
            if not all(want[j] for j in span):
                continue
            if not {ok_rows[j]["counter"] for j in span} & seen_unknown:
                fail(f"Modbus never showed the unknown rate after the {kind} at ok answer {k}")
    return len(seen_unknown)


def main():
    tmp = tempfile.mkdtemp(prefix="goniod-rate-")
    port = free_port()
    t_hup, samples = run_goniod(tmp, port)
    rows = read_session(os.path.join(tmp, "session.csv"))
    ok_rows = [r for r in rows if is_ok(r)]
    if len(ok_rows) < 3 * FPS:
        fail(f"only {len(ok_rows)} ok answers in {len(rows)} rows")
    found = events(rows, ok_rows, t_hup)
    want = expected_unknown(len(ok_rows), found)
    checked = check_session(ok_rows, found, want)
    can_unknown = check_can(tmp, rows)
    mb_unknown = check_modbus(samples, rows, ok_rows, found, want)
    print(f"ok: {len(ok_rows)} ok answers of {len(rows)}; events {found}; {checked} answers with "
          f"an unknown rate as expected, {can_unknown} of them 'Invalid' on CAN next to Ok, "
          f"{mb_unknown} seen on Modbus as rate_valid 0 / NaN; {len(samples)} Modbus reads")
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
