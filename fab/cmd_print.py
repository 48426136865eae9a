"""``fab print``: print a job on the printer, or dry-run it against the simulated printer.

    fab print JOB_DIR --port PORT --projector SPEC [--yes] [--run-dir DIR]
    fab print --resume RUN_DIR [--port PORT] [--projector SPEC] [--yes]
    fab print JOB_DIR --sim [--faults SPEC] [--seed N] [--yes] [--run-dir DIR]

The dry run is the same code as a real print: only the port URL (``sim://``), the clock (the simulator's virtual
clock) and the projector (``record:RUN_DIR/frames``) differ. At its end the simulator's ledger (what the board
physically did) is compared with the job and written to the run folder.

Keys while printing (on a terminal): ``p`` + Enter pauses before the next layer, ``r`` + Enter resumes, ``q`` +
Enter aborts safely; Ctrl-C aborts safely; Ctrl-Z pauses (it never suspends a print with the light on).
The run folder's path is printed on stdout.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
import threading

from drivers.clock import RealClock
from drivers.controls import Controls
from drivers.errors import JobError, RunFolderError
from drivers.options import Connection, Operator, RunOptions
from fab import __version__
from fab.progress import Progress

log = logging.getLogger(__name__)

HELP = "print a job (or dry-run it on the simulated printer)"
EPILOG = """projector SPEC: record:DIR | fb:/dev/fbN | window:N (display index; needs pygame)
port: a device (/dev/ttyACM0), spy:///dev/ttyACM0 to log the wire, or a sim:// URL
keys while printing: p pause, r resume, q abort (each + Enter); Ctrl-C aborts safely; Ctrl-Z pauses
exit codes: 0 ok, 1 bad job, 2 usage, 3 printer or hardware, 130 interrupted or aborted"""


def add_parser(sub):
    import argparse

    p = sub.add_parser("print", help=HELP, description=HELP + ".", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("job_dir", nargs="?", metavar="JOB_DIR", help="a job directory (job.yaml and masks/)")
    p.add_argument("--port", help="serial port or URL of the printer")
    p.add_argument("--projector", metavar="SPEC", help="record:DIR, fb:/dev/fbN or window:N")
    p.add_argument("--baud", type=int, help="baud rate (default: the job's serial.baud)")
    p.add_argument("--yes", action="store_true", help="answer every operator step with yes (dry runs, CI)")
    p.add_argument("--run-dir", metavar="DIR", help="the run folder (default ./runs/<job>-<utc time>)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue a stopped run, when that is safe")
    p.add_argument("--sim", action="store_true", help="dry run against the simulated printer (virtual clock)")
    p.add_argument("--faults", default="", type=_fault_spec, metavar="SPEC",
                   help="simulated faults, e.g. 'checksum:0.05' (--sim)")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulated faults (--sim)")
    p.add_argument("--dialect", default="marlin", type=_dialect_name, help="simulated firmware dialect (--sim)")
    p.add_argument("--json", action="store_true", help="print the run's figures as JSON on stdout (not the run "
                                                       "folder's path)")
    p.set_defaults(run=run)
    return p


def _fault_spec(text: str) -> str:
    """``--faults``: the spec as given, once :func:`sim.parse_faults` has read it (a bad one is a usage error)."""
    import argparse

    import sim

    try:
        sim.parse_faults(text)
    except sim.SimError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _dialect_name(text: str) -> str:
    """``--dialect``: the name as given, once the simulator knows it (an unknown one is a usage error)."""
    import argparse

    import sim
    from sim.dialects import dialect_named

    try:
        dialect_named(text)
    except sim.SimError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


class UsageError(Exception):
    """Options that do not go together (exit 2, as argparse's own usage errors)."""

    exit_code = 2


def _check_args(args):
    if args.resume and args.job_dir:
        raise UsageError("give either JOB_DIR or --resume RUN_DIR, not both (the run folder knows its job)")
    if not args.resume and not args.job_dir:
        raise UsageError("JOB_DIR is required (or --resume RUN_DIR)")
    if args.sim:
        if args.port:
            raise UsageError("--sim and --port exclude each other: --sim is the port")
        if args.projector:
            raise UsageError("--sim records the frames in RUN_DIR/frames (they are compared with the simulator's "
                           "ledger); --projector does not apply")
        if args.resume:
            raise UsageError("--resume cannot use --sim: the simulated printer ends with its process; to drill a "
                           "crash and resume, serve it with `python -m sim --pty` and use --port")
    else:
        if args.faults or args.seed or args.dialect != "marlin":
            raise UsageError("--faults, --seed and --dialect only apply with --sim")
        if not args.resume and not (args.port and args.projector):
            raise UsageError("a real print needs --port PORT and --projector SPEC (or --sim for a dry run)")


def _prompt(text: str) -> bool:
    sys.stderr.write(f"\n>>> {text}\n    Enter to continue, q + Enter to abort: ")
    sys.stderr.flush()
    try:
        answer = sys.stdin.readline()
    except (OSError, ValueError):
        return False
    return answer != "" and answer.strip().lower() not in ("q", "n", "no", "abort")


class _Keyboard:
    """p/r/q + Enter on a terminal, and Ctrl-Z as pause, for the length of a run.

    The keys are read by a thread that waits on the terminal and on a pipe of its own with ``select``; ``close``
    writes to the pipe and joins the thread, so none is left once the print returns (inside ``fab make`` too).
    Where ``select`` cannot wait on a terminal (Windows), keys are not read: Ctrl-C still aborts safely.
    """

    def __init__(self, controls: Controls, prompting: bool):
        self.controls = controls
        self._old = None
        self._old_int = self._old_term = None
        self._thread = None
        self._wake = None
        if threading.current_thread() is threading.main_thread():
            # A process started in the background of a shell, under nohup or by a service inherits SIGINT as
            # ignored, and Python then installs no KeyboardInterrupt handler: Ctrl-C or `kill -INT` would be lost
            # and the print would go on. Install it explicitly, and take SIGTERM as the same safe stop.
            self._old_int = signal.signal(signal.SIGINT, signal.default_int_handler)
            self._old_term = signal.signal(signal.SIGTERM, self._on_term)
            if hasattr(signal, "SIGTSTP"):
                self._old = signal.signal(signal.SIGTSTP, self._on_tstp)
        if not prompting and os.name == "posix" and sys.stdin is not None and sys.stdin.isatty():
            self._wake = os.pipe()
            self._thread = threading.Thread(target=self._read_keys, args=(sys.stdin.fileno(),), daemon=True,
                                            name="fab-print-keys")
            self._thread.start()

    @staticmethod
    def _on_term(signum, frame):
        raise KeyboardInterrupt("SIGTERM")

    def _on_tstp(self, signum, frame):
        self.controls.toggle_pause()
        state = "pausing before the next layer (r + Enter or Ctrl-Z resumes)" if self.controls.paused else "resuming"
        sys.stderr.write(f"\nfab print: {state}\n")

    def key(self, line: str) -> None:
        """Act on one line typed by the operator."""
        key = line.strip().lower()
        if key == "p":
            self.controls.pause()
            sys.stderr.write("fab print: pausing before the next layer\n")
        elif key in ("r", "c"):
            self.controls.resume()
            sys.stderr.write("fab print: resuming\n")
        elif key == "q":
            self.controls.abort("q pressed")

    def _read_keys(self, fd: int) -> None:
        import select

        wake = self._wake[0]
        pending = b""
        while True:
            try:
                ready, _, _ = select.select([fd, wake], [], [])
            except (OSError, ValueError):
                return
            if wake in ready:
                return
            try:
                chunk = os.read(fd, 1024)
            except OSError:
                return
            if not chunk:
                return  # end of input
            pending += chunk
            while b"\n" in pending:
                line, pending = pending.split(b"\n", 1)
                self.key(line.decode("utf-8", errors="replace"))

    def close(self):
        if self._thread is not None:
            os.write(self._wake[1], b"x")
            self._thread.join()
            for fd in self._wake:
                os.close(fd)
            self._thread = self._wake = None
        if self._old is not None:
            signal.signal(signal.SIGTSTP, self._old)
        if self._old_int is not None:
            signal.signal(signal.SIGINT, self._old_int)
        if self._old_term is not None:
            signal.signal(signal.SIGTERM, self._old_term)


def _progress_callback(args):
    bar = Progress(enabled=not getattr(args, "quiet", False))

    def progress(done, total, eta_s, detail):
        eta = f" ETA {_hms(eta_s)}" if eta_s is not None else ""
        bar("printing", done / total if total else None, f"{done}/{total} layers{eta} ({detail})")
    return bar, progress


def _hms(seconds):
    seconds = int(round(seconds))
    return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def run(args) -> int:
    _check_args(args)
    import pathlib

    import sim
    from drivers import session
    from fab.dry_run import ledger_problems, simulated_printer

    if args.resume:
        run_dir = pathlib.Path(args.resume)
    else:
        run_dir = pathlib.Path(args.run_dir) if args.run_dir else \
            session.default_run_dir(pathlib.Path(args.job_dir).resolve().name)
    controls = Controls()
    # Operator steps are read from stdin, so the key reader only runs when nothing will be asked.
    keyboard = _Keyboard(controls, prompting=not args.yes)
    bar, progress = _progress_callback(args)
    operator = Operator(yes=args.yes, prompt=_prompt, controls=controls, progress=progress)
    simulator = None
    heard = _Warnings()
    logging.getLogger("drivers").addHandler(heard)
    try:
        if args.sim:
            simulator = simulated_printer(args.job_dir, dialect=args.dialect, faults=args.faults, seed=args.seed)
            url, clock = sim.open_url(simulator), simulator.clock
            options = RunOptions(clock, Connection(url, args.baud), "record:@run", operator,
                                 config={"fab": __version__, "sim": True, "faults": args.faults, "seed": args.seed,
                                         "dialect": args.dialect})
            _, summary = session.print_job(args.job_dir, options, run_dir=run_dir)
        elif args.resume:
            options = RunOptions(RealClock(), Connection(args.port), args.projector, operator)
            _, summary = session.resume_job(run_dir, options)
        else:
            options = RunOptions(RealClock(), Connection(args.port, args.baud), args.projector, operator,
                                 config={"fab": __version__, "sim": False})
            _, summary = session.print_job(args.job_dir, options, run_dir=run_dir)
    except BaseException as exc:
        bar.done()
        # nothing of this print is in the folder when it was refused (a bad job, a folder in use or corrupt)
        ours = not isinstance(exc, (JobError, RunFolderError))
        if simulator is not None and run_dir.is_dir() and ours:
            _save_ledger(simulator, run_dir)
        if (run_dir / "journal.jsonl").exists() and ours:
            sys.stderr.write(f"fab print: the run stopped; its folder (journal, logs) is {run_dir}\n")
        raise
    finally:
        keyboard.close()
        logging.getLogger("drivers").removeHandler(heard)
    bar.done()
    quiet = bool(getattr(args, "quiet", False))
    stats = summary.get("stats", {})
    if not quiet:
        sys.stderr.write(f"fab print: {summary['layers']} layer(s) in {_hms(summary['elapsed_s'])} "
                         f"({'virtual' if args.sim else 'wall'} time); resends {stats.get('resends', 0)}, "
                         f"lost oks recovered {stats.get('lost_oks_recovered', 0)}, probes {stats.get('probes', 0)}\n")
    problems = None
    if simulator is not None:
        _save_ledger(simulator, run_dir)
        problems = ledger_problems(run_dir, simulator.ledger)
        if problems:
            sys.stderr.write("fab print: the simulator's ledger differs from the job:\n  " + "\n  ".join(problems)
                             + "\n")
        elif not quiet:
            sys.stderr.write("fab print: the simulator's ledger matches the job: each layer exposed once, at its Z, "
                             "through its mask, for its time\n")
    if args.json:
        print(json.dumps(run_summary(run_dir, summary, args.sim, problems, heard.messages)))
    else:
        print(run_dir)
    return 3 if problems else 0


def _save_ledger(simulator, run_dir) -> None:
    """The simulator's ledger (what the board physically did) into the run folder, atomically."""
    from design.atomic import atomic_write
    from fab.errors import FabError

    atomic_write(run_dir / "ledger.json", simulator.ledger.to_json() + "\n", error=FabError)


class _Warnings(logging.Handler):
    """The driver's warnings of one run (lost oks recovered, probes, firmware complaints), for ``--json``."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def run_summary(run_dir, summary: dict, simulated: bool, problems, warnings) -> dict:
    """``fab print --json``: the run's figures, the simulator's ledger check and the job's plan figures.

    Keys: ``run_dir``, ``job_dir``, ``layers`` (printed in this run), ``elapsed_s``, ``clock`` (``virtual`` or
    ``wall``), ``stats`` (the serial client's counters: ``resends``, ``lost_oks_recovered``, ``probes``, ...),
    ``ledger`` (null for a real print, else ``matches`` and ``problems``), ``plan`` (the job's
    :func:`fab.verdict.plan_summary`, null when its report.json is missing), ``warnings``.
    """
    import pathlib

    from fab.verdict import plan_summary

    run_dir = pathlib.Path(run_dir)
    try:
        job_dir = json.loads((run_dir / "run.json").read_text())["job_dir"]
    except (OSError, ValueError, KeyError):
        job_dir = None
    plan = None
    if job_dir is not None:
        try:
            plan = plan_summary(json.loads((pathlib.Path(job_dir) / "report.json").read_text()), job_dir)
        except (OSError, ValueError, KeyError):
            plan = None
    return {"run_dir": str(run_dir), "job_dir": job_dir, "layers": summary["layers"],
            "elapsed_s": summary["elapsed_s"], "clock": "virtual" if simulated else "wall",
            "stats": dict(summary.get("stats", {})),
            "ledger": None if problems is None else {"matches": not problems, "problems": list(problems)},
            "plan": plan, "warnings": list(warnings)}
