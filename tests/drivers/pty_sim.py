"""The simulated printer over a real pty, in a process of its own (``python -m sim --pty``), for the tests that
run ``fab print`` or a dying host against it: the environment, the fixture's servers and how to stop one."""

import os
import pathlib
import signal
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
# Only this branch's subcommand is registered: the CLI skeleton lists modules other branches provide.
FAB = ("import sys, fab.cli as c; c.COMMANDS = {'print': 'fab.cmd_print'}; sys.exit(c.main(sys.argv[1:]))")


def pty_servers(tmp_path):
    """``start(faults, seed)`` to start a simulated printer on a new pty (its process, the pty's path, its ledger
    file), and ``close()`` to end every one started."""
    servers = []

    def start(faults="", seed=0):
        ledger = tmp_path / f"ledger{len(servers)}.json"
        proc = subprocess.Popen([sys.executable, "-m", "sim", "--pty", "--faults", faults, "--seed", str(seed),
                                 "--ledger", str(ledger), "--start-z-mm", "1"], env=ENV, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        servers.append(proc)
        path = proc.stdout.readline().strip()
        assert path.startswith("/dev/"), proc.stderr.read()
        return proc, path, ledger

    def close():
        for proc in servers:
            if proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=10)

    return start, close


def stop_printer(proc, ledger_path):
    """Stop the simulated printer ``proc`` (SIGTERM) and read the ledger it wrote."""
    import sim

    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=10)
    return sim.Ledger.from_json(ledger_path.read_text())
