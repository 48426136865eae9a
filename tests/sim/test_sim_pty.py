"""``python -m sim --pty`` in another process, talked to over a real pty with pyserial. Bounded: the board's
clock runs 50x faster than wall time, every wait has a deadline."""

import json
import os
import pathlib
import select
import signal
import subprocess
import sys

import pytest
import serial

from sim.lines import numbered

ROOT = pathlib.Path(__file__).resolve().parents[2]


def spawn(tmp_path, *extra):
    ledger = tmp_path / "ledger.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "sim", "--pty", "--time-scale", "50", "--start-z-mm", "2",
                             "--ledger", str(ledger), *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env, text=True)
    return proc, ledger


def next_path(proc, timeout_s=10.0):
    ready, _, _ = select.select([proc.stdout], [], [], timeout_s)
    assert ready, "the simulator printed no device path"
    return proc.stdout.readline().strip()


def until_ok(port, limit=30):
    out = []
    for _ in range(limit):
        line = port.readline().decode().strip()
        out.append(line)
        if not line or line.startswith("ok"):
            break
    return out


def stop(proc):
    proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise


def test_pty_round_trip(tmp_path):
    proc, ledger = spawn(tmp_path)
    try:
        path = next_path(proc)
        assert path.startswith("/dev/pts/")
        port = serial.Serial(path, 115200, timeout=5)
        script = ["M110 N0", "G28", "G1 Z0.05 F300", "M400", "M114", "M106 S255", "G4 P1000", "M107", "M105"]
        replies = {}
        for n, cmd in enumerate(script):
            port.write((numbered(n, cmd) + "\n").encode())
            replies[cmd] = until_ok(port)
            assert replies[cmd][-1].startswith("ok"), (cmd, replies[cmd])
        assert replies["M114"][0] == "X:0.00 Y:0.00 Z:0.05 E:0.00 Count X:0 Y:0 Z:20"
        assert replies["M105"] == ["ok T:21.2 /0.0 B:22.9 /0.0"]
        port.write(b"N9 M105*0\n")
        assert until_ok(port) == ["Error:checksum mismatch, Last Line: 8", "Resend: 9", "ok"]
        port.close()
    finally:
        assert stop(proc) == 0
    data = json.loads(ledger.read_text())
    (z_um, t_on, t_off), = data["exposures"]
    assert z_um == 50 and t_off - t_on == pytest.approx(1.0, abs=0.5)  # 1 s of board time, scheduling slack
    assert [e["kind"] for e in data["events"]].count("homed") == 1


def test_pty_faults_and_reconnect_after_disconnect(tmp_path):
    proc, ledger = spawn(tmp_path, "--faults", "checksum@2,disconnect@4", "--seed", "1")
    try:
        port = serial.Serial(next_path(proc), 115200, timeout=5)
        port.write((numbered(0, "M110 N0") + "\n").encode())
        # the banner may or may not be there: pyserial flushes input on open, racing the server's first write
        assert until_ok(port)[-1] == "ok"
        port.write((numbered(1, "M105") + "\n").encode())
        assert until_ok(port) == ["Error:checksum mismatch, Last Line: 0", "Resend: 1", "ok"]
        port.write((numbered(1, "M105") + "\n").encode())
        assert until_ok(port)[-1].startswith("ok")
        port.write((numbered(2, "M106") + "\n").encode())  # line 4: the link drops
        with pytest.raises(serial.SerialException):
            for _ in range(10):
                port.readline()
        port.close()
        new_path = next_path(proc)  # a new pair is served
        port = serial.Serial(new_path, 115200, timeout=5)
        port.write((numbered(3, "M107") + "\n").encode())
        assert until_ok(port) == ["ok"]
        port.close()
    finally:
        assert stop(proc) == 0
    kinds = [e["kind"] for e in json.loads(ledger.read_text())["events"]]
    assert "disconnect" in kinds and kinds.count("light_on") == kinds.count("light_off") == 1


def test_bad_spec_exits_3(tmp_path):
    proc, _ = spawn(tmp_path, "--faults", "reset@zero")
    assert proc.wait(timeout=10) == 3
    assert "'reset@zero'" in proc.stderr.read()


def test_sigint_is_a_clean_stop_too(tmp_path):
    proc, ledger = spawn(tmp_path)
    next_path(proc)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=10) == 0
    assert json.loads(ledger.read_text())["events"][0]["kind"] in ("connect", "power_on")
