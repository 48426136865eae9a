"""``python -m sim.bench [--layers N] [--faults SPEC] [--seed N]``: how fast a whole print dry-runs.

Drives a layer loop (lift, lower, M400, M114, light on, dwell, light off) through ``sim://`` with a minimal
one-line-in-flight host, and prints virtual time, wall time and the ratio. A figure, not a test.
"""

from __future__ import annotations

import argparse
import time

import serial

from sim.firmware_config import FirmwareConfig
from sim.lines import numbered
from sim.registry import forget, open_url
from sim.simulator import Simulator


def run(layers: int = 400, faults: str = "", seed: int = 1, exposure_ms: int = 3000) -> dict:
    wall0 = time.perf_counter()
    printer = Simulator(faults=faults, seed=seed, config=FirmwareConfig(start_z_mm=10.0))
    url = open_url(printer)
    port = serial.serial_for_url(url, timeout=30.0)
    n = -1
    sent = 0

    def send(cmd: str) -> None:
        nonlocal n, sent
        n = 0 if cmd.startswith("M110") else n + 1
        while True:
            port.write((numbered(n, cmd) + "\n").encode())
            sent += 1
            resend = None
            while True:
                line = port.readline().decode().strip()
                if not line:
                    break
                if line.startswith("Resend"):
                    resend = int(line.split(":")[1])
                if line.startswith("ok"):
                    break
            if resend is None:
                return
            n = resend

    send("M110 N0")
    send("G28")
    for layer in range(1, layers + 1):
        z = layer * 0.05
        for cmd in (f"G1 Z{z + 5:.3f} F120", f"G1 Z{z:.3f} F60", "M400", "M114", "M106 S255",
                    f"G4 P{exposure_ms}", "M107"):
            send(cmd)
    wall = time.perf_counter() - wall0
    port.close()
    forget(url)
    virtual = printer.clock.monotonic()
    return {"layers": layers, "lines_sent": sent, "virtual_s": virtual, "wall_s": wall,
            "speedup": virtual / wall, "exposures": len(printer.ledger.exposures())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.bench")
    p.add_argument("--layers", type=int, default=400)
    p.add_argument("--faults", default="")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    r = run(args.layers, args.faults, args.seed)
    print(f"{r['layers']} layers, {r['lines_sent']} lines: {r['virtual_s'] / 60:.1f} min of printer time in "
          f"{r['wall_s']:.2f} s wall ({r['speedup']:.0f}x), {r['exposures']} exposures")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
