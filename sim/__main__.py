"""``python -m sim --pty [--dialect D] [--faults SPEC] [--seed N] [--ledger FILE]``: a simulated printer on a pty.

Prints the device path (``/dev/pts/N``) on stdout, one line, flushed, then serves in real time until SIGTERM or
SIGINT; a disconnect fault prints a new path. Diagnostics go to stderr. Exit codes: 0 after a clean stop,
2 usage, 3 a bad fault spec or option (:class:`sim.errors.SimError`).
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys

from sim.clock import RealClock
from sim.dialects import DIALECTS
from sim.errors import SimError
from sim.firmware_config import config_from_strings
from sim.pty import PtyServer
from sim.simulator import Simulator


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sim", description="A simulated Marlin-like resin printer board.")
    p.add_argument("--pty", action="store_true", required=True, help="serve on a pty pair (the only mode)")
    p.add_argument("--dialect", default="marlin", help=", ".join(DIALECTS))
    p.add_argument("--advanced-ok", action="store_true", help="Marlin's ADVANCED_OK replies")
    p.add_argument("--faults", default="", help="fault spec, e.g. 'checksum:0.05,reset@120' (docs/sim.md)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random faults")
    p.add_argument("--ledger", metavar="FILE", help="write the ledger (JSON) here on exit")
    p.add_argument("--transcript", metavar="FILE", help="write the conversation here on exit")
    p.add_argument("--time-scale", type=float, default=1.0, metavar="K",
                   help="run the board's clock K times faster than wall time (moves, dwells, keep-alives)")
    p.add_argument("--start-z-mm", type=float, default=None, help="where the plate is at power-on (default 40)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a FirmwareConfig field, e.g. --set z_max_mm=120 --set light_on=M3 --set light_off=M5")
    p.add_argument("-v", "--verbose", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING, stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        settings = {}
        for item in args.set:
            key, sep, value = item.partition("=")
            if not sep:
                raise SimError(f"--set {item!r}: expected KEY=VALUE")
            settings[key.strip()] = value.strip()
        if args.start_z_mm is not None:
            settings["start_z_mm"] = str(args.start_z_mm)
        config = config_from_strings(settings)
        simulator = Simulator(dialect=args.dialect, faults=args.faults, seed=args.seed,
                              clock=RealClock(scale=args.time_scale), advanced_ok=args.advanced_ok, config=config)
    except SimError as e:
        print(f"python -m sim: error: {e}", file=sys.stderr)
        return SimError.exit_code

    def announce(path: str) -> None:
        try:
            print(path, flush=True)
        except BrokenPipeError:  # nobody reads our stdout any more; serve on regardless
            logging.getLogger("sim").warning("serving on %s (stdout is closed)", path)

    server = PtyServer(simulator, announce)

    def on_signal(signum, frame):
        server.stop()
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        server.serve()
    finally:
        if args.ledger:
            simulator.ledger.save(args.ledger)
        if args.transcript:
            with open(args.transcript, "w", encoding="utf-8") as f:
                f.write(simulator.transcript_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
