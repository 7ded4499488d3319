"""Tare and direction over Modbus holding registers: applied on top of the
calibration, written to the state directory, and still in force after a
restart of goniod; a state file corrupted behind goniod's back is refused on
SIGHUP and the state in use stays; at start-up goniod falls back to its own
copy of the last state it wrote, and with no copy to trust it publishes no
angle (StateRefused) until a command sets the state."""
import os
import signal
import sys
import tempfile
import time

from pymodbus.client import ModbusTcpClient

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import Goniod, config_text, fail, free_port

HOLD = 7.5  # the synthetic surface holds this angle


def read(c):
    r = c.read_input_registers(0, count=37, device_id=1).registers
    return (c.convert_from_registers(r[0:2], c.DATATYPE.FLOAT32, word_order="big"), r[19],
            c.convert_from_registers(r[34:36], c.DATATYPE.FLOAT32, word_order="big"), r[33])


def settle(c, seconds=1.0):
    """Mean of the valid angles read over `seconds` (the filter and the queue settle)."""
    end, vals = time.time() + seconds, []
    while time.time() < end:
        a, valid, _, _ = read(c)
        if valid:
            vals.append(a)
        time.sleep(0.05)
    if not vals:
        fail("no valid angle over Modbus")
    return sum(vals) / len(vals)


def start(tmp, port):
    text = config_text(tmp, port).replace(
        "trajectory: {kind: sine, amplitude_deg: 15.0, frequency_hz: 0.2}",
        f"trajectory: {{kind: steps, step_angles_deg: [{HOLD}], hold_s: 1000}}")
    g = Goniod(text, tmp=tmp)
    if not g.read_notify("READY=1", timeout=20):
        fail("no READY=1; stderr:\n" + g.log())
    c = ModbusTcpClient("127.0.0.1", port=port, timeout=1)
    if not c.connect():
        fail("cannot connect to Modbus")
    return g, c


def reload_with_corrupt_state(g, c, state):
    """SIGHUP with a state file goniod cannot trust: refused, logged, the state in
    use kept (falling back to tare 0 would move the angle and keep it ok)."""
    with open(state, "w") as f:
        f.write("tare_deg: 2.5\ndirection: 2\nenabled: true\n")
    g.signal(signal.SIGHUP)
    if not g.read_notify("READY=1", timeout=10):
        fail("no READY=1 after SIGHUP; stderr:\n" + g.log())
    time.sleep(0.3)
    a = settle(c)
    if abs(a + 5.0) > 0.02:
        fail(f"after a reload with a corrupt state file the angle is {a}, expected -5 (state kept)")
    if "state file refused on reload" not in g.log():
        fail("the refused state file is not logged; stderr:\n" + g.log())
    return a


def reload_with_new_state(g, c, state):
    """SIGHUP with a valid state file edited by hand: the angle and the Modbus
    settings registers (33 direction, 34-35 tare offset) show it."""
    with open(state, "w") as f:
        f.write("tare_deg: 3.0\ndirection: -1\nenabled: true\n")
    g.signal(signal.SIGHUP)
    if not g.read_notify("READY=1", timeout=10):
        fail("no READY=1 after SIGHUP; stderr:\n" + g.log())
    time.sleep(0.3)
    a = settle(c)
    _, _, offset, direction = read(c)
    if abs(a + 4.5) > 0.02 or abs(offset - 3.0) > 1e-6 or direction != 0xFFFF:
        fail(f"after reloading tare 3, direction -1: angle {a} (want -4.5), registers "
             f"offset {offset} direction 0x{direction:04x}")
    with open(state, "w") as f:  # corrupt again for the restart phase
        f.write("tare_deg: 2.5\ndirection: 2\nenabled: true\n")
    return a


def restart_with_refused_state(tmp, port, state):
    """The state file is corrupt at start-up: goniod's copy (.bak) is used; with
    the copy corrupt too, no angle is ok (status bit 9) until a tare write."""
    g, c = start(tmp, port)
    try:
        a6 = settle(c)
        if abs(a6 + 5.0) > 0.02:
            fail(f"with a corrupt state file and a good copy the angle is {a6}, expected -5")
        if "using goniod's last copy" not in g.log():
            fail("the fallback to the copy is not logged; stderr:\n" + g.log())
    finally:
        c.close()
        g.stop()
    with open(state + ".bak", "w") as f:
        f.write("tare_deg: 1e20\n")
    g, c = start(tmp, port)
    try:
        end = time.time() + 1.0
        while time.time() < end:
            r = c.read_input_registers(0, count=20, device_id=1).registers
            if r[19] or r[8] & 0x0001 or not r[8] & 0x0200:
                fail(f"with nothing to trust: valid {r[19]}, status 0x{r[8]:04x} (want 0x0200 set, no ok)")
            time.sleep(0.05)
        if "no angle until a command or a reload" not in g.log():
            fail("the refused state is not logged; stderr:\n" + g.log())
        c.write_registers(34, c.convert_to_registers(2.5, c.DATATYPE.FLOAT32, word_order="big"), device_id=1)
        time.sleep(0.5)
        a7 = settle(c)  # direction from the config (+1): 7.5 - 2.5
        if abs(a7 - 5.0) > 0.02:
            fail(f"after a tare write the angle is {a7}, expected +5")
        return a6, a7
    finally:
        c.close()
        g.stop()


def main():
    tmp = tempfile.mkdtemp(prefix="goniod-tare-")
    port = free_port()
    g, c = start(tmp, port)
    try:
        a0 = settle(c)
        if abs(a0 - HOLD) > 0.02:
            fail(f"before tare the angle is {a0}, expected {HOLD}")
        c.write_register(32, 1, device_id=1)  # zero here
        time.sleep(0.5)
        a1 = settle(c)
        if abs(a1) > 0.02:
            fail(f"after tare the angle is {a1}, expected 0")
        c.write_register(33, 0xFFFF, device_id=1)  # direction -1
        time.sleep(0.5)
        a2 = settle(c)
        _, _, offset, direction = read(c)
        if abs(a2) > 0.02 or direction != 0xFFFF or abs(offset - HOLD) > 0.02:
            fail(f"after direction -1: angle {a2}, offset {offset}, direction {direction}")
        # set the offset explicitly to 2.5: reads -(7.5 - 2.5) = -5 with direction -1
        c.write_registers(34, c.convert_to_registers(2.5, c.DATATYPE.FLOAT32, word_order="big"), device_id=1)
        time.sleep(0.5)
        a3 = settle(c)
        if abs(a3 + 5.0) > 0.02:
            fail(f"with offset 2.5 and direction -1 the angle is {a3}, expected -5")
        state = os.path.join(tmp, "state", "rudder.state.yaml")
        if not os.path.exists(state):
            fail("no state file written")
    finally:
        c.close()
        g.stop()
    # restart: the state survives
    g, c = start(tmp, port)
    try:
        a4 = settle(c)
        if abs(a4 + 5.0) > 0.02:
            fail(f"after restart the angle is {a4}, expected -5 (tare and direction kept)")
        a5 = reload_with_corrupt_state(g, c, os.path.join(tmp, "state", "rudder.state.yaml"))
        reload_with_new_state(g, c, os.path.join(tmp, "state", "rudder.state.yaml"))
    finally:
        c.close()
        g.stop()
    try:
        a6, a7 = restart_with_refused_state(tmp, port, os.path.join(tmp, "state", "rudder.state.yaml"))
        print(f"ok: tare {a1:+.4f}, direction {a2:+.4f}, offset {a3:+.4f}, after restart {a4:+.4f}, "
              f"after a refused reload {a5:+.4f}, from the copy {a6:+.4f}, "
              f"after a tare with nothing trusted {a7:+.4f} deg")
    finally:
        g.cleanup()


if __name__ == "__main__":
    main()
