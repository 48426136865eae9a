"""A print run from end to end: check the job, make the run folder, open projector and port, run, clean up.

The run folder (``--run-dir``) holds everything needed to understand or resume a run:

- ``run.json``: job directory and hash, port, projector, baud, the configuration and versions (machine-read by
  ``--resume``);
- ``run.log``: begins with the versions, configuration and the job's hash, then every log message of the run;
- ``journal.jsonl``: the per-layer journal (:mod:`drivers.journal_file`, its records :mod:`drivers.journal`);
- ``serial.log``: every line written to and read from the printer, with clock times;
- ``frames/``: for a ``record:`` projector given as ``record:@run``, the frames shown.

The folder is locked for the length of a run (an ``flock`` on the folder itself, which the kernel drops when the
process ends, however it ends): a second ``fab print`` on it, or a ``--resume`` of it, is refused meanwhile.
"""

from __future__ import annotations

import datetime
import errno
import importlib.metadata
import json
import logging
import os
import pathlib
import platform

from drivers import journal as jr
from drivers.atomic import write_atomic
from drivers.client import GcodeClient
from drivers.errors import JobError, ResumeRefused, RunFolderError
from drivers.job import load_job
from drivers.job_checks import preflight
from drivers.journal_file import JOURNAL_FILE, Journal, read_records
from drivers.options import RunOptions
from drivers.phase import Phase
from drivers.projector import open_projector
from drivers.resume import plan_resume
from drivers.runner import Devices, Runner
from drivers.zstage import ZStage

log = logging.getLogger(__name__)

RUN_FILE = "run.json"


def versions() -> dict[str, str]:
    """Versions of Python and of the libraries a run depends on."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("fab4d", "pyserial", "numpy", "pillow", "PyYAML"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _utc():
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


class _Forward(logging.Handler):
    """Passes records on to the root logger's handlers, at the level the console was configured for."""

    def __init__(self, level):
        super().__init__(level)

    def emit(self, record):
        for handler in logging.getLogger().handlers:
            if record.levelno >= handler.level:
                handler.handle(record)


class _RunLog:
    """``run.log`` (header + log records of the run) and ``serial.log`` (the wire), open for the run's length."""

    def __init__(self, run_dir: pathlib.Path, header: dict):
        self.path = run_dir / "run.log"
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(f"# fab print run log, {_utc()}\n")
            for key, value in header.items():
                f.write(f"# {key}: {json.dumps(value) if not isinstance(value, str) else value}\n")
        self.handler = logging.FileHandler(self.path, encoding="utf-8")
        self.handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        self.handler.setLevel(logging.INFO)
        # run.log gets INFO and up whatever the console shows: the drivers logger goes to INFO for the run,
        # and records reach the console's handlers only at the level the CLI configured.
        self._logger = logging.getLogger("drivers")
        self._old = (self._logger.level, self._logger.propagate)
        self._console_level = logging.getLogger().getEffectiveLevel()
        if self._logger.getEffectiveLevel() > logging.INFO:
            self._logger.setLevel(logging.INFO)
        self._logger.propagate = False
        self._forward = _Forward(self._console_level)
        self._logger.addHandler(self.handler)
        self._logger.addHandler(self._forward)
        self.serial = open(run_dir / "serial.log", "a", encoding="utf-8")

    def transcript(self, direction, text, t):
        self.serial.write(f"{t:12.3f} {direction} {text}\n")

    def close(self):
        self._logger.removeHandler(self.handler)
        self._logger.removeHandler(self._forward)
        self._logger.setLevel(self._old[0])
        self._logger.propagate = self._old[1]
        self.handler.close()
        self.serial.close()


class RunLock:
    """An exclusive lock on a run folder, held for the length of a run: ``flock`` on the folder itself.

    ``flock`` dies with its process (``kill -9`` included), so a lock is never stale; and nothing is left in the
    folder. Where the platform or file system has no ``flock``, the folder is not locked (a warning says so).

    Raises
    ------
    RunFolderError
        From :meth:`acquire`, when another process holds the folder.
    """

    def __init__(self, run_dir):
        self.run_dir = pathlib.Path(run_dir)
        self._fd = None

    def acquire(self) -> "RunLock":
        try:
            import fcntl
        except ImportError:  # Windows
            log.warning("%s: run folders cannot be locked on this platform", self.run_dir)
            return self
        try:
            fd = os.open(self.run_dir, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        except OSError as exc:
            raise RunFolderError(f"{self.run_dir}: cannot open the run folder: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise RunFolderError(f"{self.run_dir} is in use by another fab print (the run folder is locked): "
                                     "wait for it to end, or choose another --run-dir") from None
            log.warning("%s: cannot lock the run folder (%s); going on unlocked", self.run_dir, exc.strerror)
            return self
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
        return False


def read_run_file(run_dir: pathlib.Path) -> dict:
    """The run folder's ``run.json``, checked for the keys a resume needs.

    Raises
    ------
    RunFolderError
        If there is no run.json (not a run folder), or it is not valid JSON, or lacks a key.
    """
    path = run_dir / RUN_FILE
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunFolderError(f"{run_dir} is not a run folder ({path} is missing)") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise RunFolderError(f"{path} is corrupt ({exc}): this run cannot be resumed; start a new run") from None
    missing = [key for key in ("job_dir", "port", "projector", "baud", "versions", "config")
               if not isinstance(meta, dict) or key not in meta]
    if missing:
        raise RunFolderError(f"{path} is corrupt (no {', '.join(missing)}): this run cannot be resumed; start a "
                             "new run")
    return meta


def default_run_dir(job_name: str, base=".") -> pathlib.Path:
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return pathlib.Path(base) / "runs" / f"{job_name or 'job'}-{stamp}"


def _resolve_projector_spec(spec: str, run_dir: pathlib.Path) -> str:
    if spec == "record:@run":
        return f"record:{run_dir / 'frames'}"
    return spec


def print_job(job_dir, options: RunOptions, *, run_dir=None):
    """Check the job, then print it; returns ``(run_dir, summary)``.

    Parameters
    ----------
    job_dir : path
    options : RunOptions
        Its ``connection.port_url`` and ``projector_spec`` are required; ``connection.baud`` defaults to the
        job's ``serial.baud``.
    run_dir : path or None
        Where the run folder goes (created; must not hold a journal yet); ``./runs/<job>-<utc>`` when None.

    Raises
    ------
    ValueError
        If ``options`` lacks the port URL or the projector.
    JobError
        The job fails its checks (nothing was sent to the printer).
    RunFolderError
        ``run_dir`` cannot be made (under a file, no permission), or another ``fab print`` holds it.
    PrinterError
        The printer, port or projector failed; the run folder's journal says where it stopped.
    """
    if not options.connection.port_url or not options.projector_spec:
        raise ValueError("print_job needs options.connection.port_url and options.projector_spec")
    job = load_job(job_dir)  # every check, before the port is opened
    preflight(job)
    run_dir = pathlib.Path(run_dir) if run_dir else default_run_dir(job.name)
    if run_dir.exists() and not run_dir.is_dir():
        raise RunFolderError(f"{run_dir} exists and is not a folder: choose another --run-dir")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)  # an existing folder stays as it is until its lock is held
    except OSError as exc:
        raise RunFolderError(f"cannot make the run folder {run_dir}: {exc.strerror}") from None
    with RunLock(run_dir):
        if (run_dir / JOURNAL_FILE).exists():
            raise JobError(f"{run_dir} already holds a run (journal.jsonl): choose a new --run-dir, or --resume it")
        meta = {"job_dir": str(pathlib.Path(job_dir).resolve()), "job_name": job.name, "job_sha256": job.sha256,
                "port": options.connection.port_url,
                "projector": _resolve_projector_spec(options.projector_spec, run_dir),
                "baud": options.connection.baud or job.baud, "started_utc": _utc(),
                "config": dict(options.config), "versions": versions()}
        write_atomic(run_dir / RUN_FILE, json.dumps(meta, indent=1))
        return run_dir, _run(job, run_dir, meta, None, options)


def resume_job(run_dir, options: RunOptions):
    """Continue a run that stopped, when its journal and the printer say that is safe; returns ``(run_dir, summary)``.

    ``options.connection.port_url``, ``.baud`` and ``options.projector_spec``, where given, replace the run
    folder's (the printer on another port after a reboot of the host); ``options.config`` is not used (the run
    keeps the configuration it began with).

    Raises
    ------
    ResumeRefused
        Saying why it is not safe (see :func:`drivers.resume.plan_resume`, plus: the printer rebooted when the
        port was opened, or it reports another Z than the journal).
    RunFolderError
        ``run_dir`` is not a run folder, another ``fab print`` holds it, or its run.json or journal is corrupt.
    """
    run_dir = pathlib.Path(run_dir)
    if not run_dir.is_dir():
        raise RunFolderError(f"{run_dir} is not a run folder ({'a file' if run_dir.exists() else 'no such folder'})")
    with RunLock(run_dir):
        meta = read_run_file(run_dir)
        try:
            records = read_records(run_dir / JOURNAL_FILE)
        except FileNotFoundError as exc:
            raise RunFolderError(f"{run_dir} is not a run folder ({exc.filename} is missing)") from None
        job = load_job(meta["job_dir"])
        preflight(job)
        plan = plan_resume(records, job)
        if options.connection.port_url:
            meta["port"] = options.connection.port_url
        if options.connection.baud:
            meta["baud"] = options.connection.baud
        if options.projector_spec:
            meta["projector"] = _resolve_projector_spec(options.projector_spec, run_dir)
        return run_dir, _run(job, run_dir, meta, plan, options)


def _run(job, run_dir, meta, plan, options: RunOptions):
    """Open the projector and the port, connect, prepare the stage (and, on resume, check its position), run."""
    clock = options.clock
    conn = options.connection
    start_index = plan.next_index if plan else 0
    header = {"versions": meta["versions"], "job": meta["job_dir"], "job_sha256": job.sha256, "port": meta["port"],
              "projector": meta["projector"], "baud": meta["baud"], "config": meta["config"],
              "mode": "resume from layer %d" % start_index if plan else "new run"}
    runlog = _RunLog(run_dir, header)
    journal = Journal(run_dir / JOURNAL_FILE, clock)
    projector = client = None
    try:
        size = (job.projector.width_px, job.projector.height_px)
        projector = open_projector(meta["projector"], clock=clock, size=size)
        projector.black()  # before the port is opened: every connect begins dark
        if plan is None:
            journal.append(jr.RunStart(job_sha256=job.sha256, layers=len(job.layers), port=meta["port"],
                                       projector=meta["projector"]))
        else:
            journal.append(jr.ResumeStart(from_layer=start_index, expected_z_um=plan.expected_z_um,
                                          port=meta["port"], projector=meta["projector"]))
        phase = Phase.CONNECTING
        try:
            port = conn.opener(meta["port"], meta["baud"])
            client = GcodeClient(port, clock, conn.client, transcript=runlog.transcript,
                                 reopen=lambda: conn.opener(meta["port"], meta["baud"]))
            # the light-off goes first of all, unnumbered: a host that died may have left the light on
            light_off = job.light.off_gcode if job.light.mode == "gcode" else None
            caps = client.connect(conn.connect, light_off=light_off)
            journal.append(jr.Connected(booted=client.booted, firmware=caps.get("FIRMWARE_NAME", "")))
            log.info("connected to %s: %s (capabilities %s)", meta["port"], caps.get("FIRMWARE_NAME", "?"),
                     ", ".join(f"{k}={v}" for k, v in caps.items() if k != "FIRMWARE_NAME"))
            phase = Phase.PREPARING
            z = job.z_stage
            zstage = ZStage(client, min_um=z.min_um, max_um=z.max_um, feed_mm_min=z.feed_mm_min,
                            home_gcode=z.home_gcode)
            zstage.prepare()
            if plan is not None:
                phase = Phase.CHECKING_RESUME
                _adopt(zstage, client, plan, job, journal)
        except BaseException as exc:
            # Nothing was lit or moved yet: the projector is black, the light was never switched on.
            projector.black()
            journal.append(jr.Stopped.after(exc, layer=None, phase=phase.value, projector_black=True,
                                            light_off=True, motion_stopped=True))
            raise
        runner = Runner(job, Devices(client, zstage, projector, clock), journal, options.operator)
        summary = runner.run(start_index)
        summary["run_dir"] = str(run_dir)
        return summary
    finally:
        if projector is not None:
            try:
                projector.black()
            finally:
                projector.close()
        if client is not None:
            client.close()
        journal.close()
        runlog.close()


def _adopt(zstage, client, plan, job, journal):
    """On resume: the printer must not have rebooted, and must still be where the journal left it."""
    nxt = job.layers[plan.next_index]
    if client.booted:
        journal.append(jr.BoardResetSeen(detail="the board sent start when the port was opened for resume"))
        raise ResumeRefused("the printer rebooted when the port was opened (it sent 'start'): its position is "
                            "lost; start a new run (see docs/printing.md on DTR resets)")
    if nxt.home_before:
        return  # the next layer homes anyway
    reported = zstage.position()
    if reported.z_um not in plan.expected_z_um and not any(
            abs(reported.z_mm * 1000 - z) <= max(zstage.tolerance_um, reported.resolution_um + 0.5)
            for z in plan.expected_z_um):
        journal.append(jr.ResumeRefusal(reason="position", reported_um=reported.z_um))
        raise ResumeRefused(f"the printer reports Z = {reported.z_mm} mm but the journal expects "
                            f"{' or '.join(f'{z / 1000:.3f}' for z in plan.expected_z_um)} mm: "
                            "the stage moved or was re-homed since")
    zstage.homed = True
    zstage.z_um = min(plan.expected_z_um, key=lambda z: abs(z - reported.z_mm * 1000))
    journal.append(jr.Adopted(z_um=zstage.z_um, reported_um=reported.z_um))
