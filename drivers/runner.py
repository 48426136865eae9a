"""The job runner: a checked job, layer by layer, with a safe stop on every exit path and a journal to resume from.

One layer: (home when asked,) move, barrier, verify the position, expose, verify the position again. The dose
is the time the mask is shown with the light on, timed by the host from show to black, on the injected clock.

The exposure is bounded on the board's side wherever the firmware allows (``light.mode: gcode`` on firmware that
reports every refused line): the light-on, a dwell ``G4 P<exposure + EXPOSURE_GUARD_S>`` and the light-off go to
the board as one burst, so a host that dies mid-exposure leaves the light on for that dwell at most. The mask is
shown once the light-on is acknowledged (sooner than the dwell could end; otherwise that attempt gives no dose
and is made again), and black ends the dose after ``exposure_s``; the board's light-off follows a little later,
behind black. Elsewhere (``light.mode: projector``, where the image is the light, and firmware that drops
refused lines without a word) the light is switched on behind black, the mask shown and timed, black, light off:
only the host bounds it.

Operator steps are prompts; pause takes effect between layers, abort at once. :class:`Safety` makes the
shutdown rule true on any failure or interruption: the projector goes black first, then the light off, then
motion stops, then the journal records where the run stopped.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass

from drivers.client import State
from drivers.errors import BoardReset, PortError, PrinterError, ResumeRefused, RunAborted
from drivers.job import Job, Layer
from drivers import journal as jr

log = logging.getLogger(__name__)

EXPOSURE_SLICE_S = 0.25  # how often an exposure looks at the abort flag
LIGHT_COMMAND_TIMEOUT_S = 1.0  # light commands are instant: a lost ok is found (and probed for) quickly
# A board-bounded exposure dwells the exposure plus this guard: the host's black, not the board's light-off, ends
# the dose, even when the host reads the light-on's ok (and so shows the mask) late by up to this (a busy host).
# It costs as much print time per layer.
EXPOSURE_GUARD_S = 0.5
EXPOSURE_ATTEMPTS = 5  # attempts whose light-on was not acknowledged in time (each gives no dose) before giving up
STOP_WAIT_MAX_S = 10.0  # a safe stop waits for a move or a board's dwell shorter than this; longer ones get M112


class Controls:
    """Pause, resume and abort requests from another thread (the keyboard) or a signal handler."""

    def __init__(self):
        self._pause = threading.Event()
        self._abort = threading.Event()
        self.abort_reason = ""

    def pause(self):
        self._pause.set()

    def resume(self):
        self._pause.clear()

    def toggle_pause(self):
        (self.resume if self.paused else self.pause)()

    def abort(self, reason="abort requested"):
        self.abort_reason = reason
        self._abort.set()

    @property
    def paused(self):
        return self._pause.is_set()

    @property
    def aborted(self):
        return self._abort.is_set()


class Light:
    """The curing light: switched by G-code (``light.mode: gcode``) or the image itself (``projector``)."""

    def __init__(self, job: Job, client):
        self.mode = job.light.mode
        self.on_gcode = job.light.on_gcode
        self.off_gcode = job.light.off_gcode
        self.client = client
        self.on_ = False

    def on(self) -> None:
        """Switch the light on (gcode mode; in projector mode the image is the light).

        Called behind a black image: the dose only starts when the mask is shown, so neither the latency of the
        command nor a lost ``ok`` recovered by a probe changes the dose.
        """
        self.on_ = True  # on from the moment the command may have reached the firmware
        if self.mode == "gcode":
            self.client.command(self.on_gcode, timeout_s=LIGHT_COMMAND_TIMEOUT_S)

    def off(self, timeout_s=None) -> None:
        if self.mode == "gcode":
            self.client.command(self.off_gcode, timeout_s=timeout_s or LIGHT_COMMAND_TIMEOUT_S)
        self.on_ = False

    @property
    def board_bounded(self) -> bool:
        """Whether exposures go to the board as light-on, dwell, light-off in one burst: G-code light, and firmware
        that reports every refused line (against one that drops lines silently, a lost dwell would go unseen)."""
        return self.mode == "gcode" and not getattr(self.client, "resend_on_timeout", False)


def planned_layer_s(job: Job, layer: Layer, z_before: int | None) -> float:
    """The planned seconds of one layer: exposure, the move to its Z, homing when asked."""
    feed = job.z_stage.feed_mm_min
    t = layer.exposure_s
    if layer.home_before:
        start = z_before if z_before is not None else job.z_stage.max_um
        t += abs(start - job.z_stage.min_um) / 1000.0 / feed * 60.0
        z_before = job.z_stage.min_um
    if z_before is not None:
        t += abs(layer.z_um - z_before) / 1000.0 / feed * 60.0
    return t


class Runner:
    """Runs a checked job on a connected client, a Z stage and a projector.

    Parameters
    ----------
    job : Job
    client : GcodeClient
    zstage : ZStage
    projector : Projector
    clock : Clock
    journal : Journal
    prompt : callable(str) -> bool
        Asks the operator; False aborts. Not called when ``yes`` is True.
    yes : bool
        Answer every operator step with yes (dry runs, CI).
    controls : Controls or None
    progress : callable(done: int, total: int, eta_s: float | None, detail: str) or None
    """

    def __init__(self, job, client, zstage, projector, clock, journal, *, prompt=None, yes=False, controls=None,
                 progress=None):
        self.job = job
        self.client = client
        self.zstage = zstage
        self.projector = projector
        self.clock = clock
        self.journal = journal
        self.prompt = prompt
        self.yes = yes
        self.controls = controls or Controls()
        self.progress = progress
        self.light = Light(job, client)
        self.phase = "idle"
        self.layer: Layer | None = None
        self.exposure_started: float | None = None  # when the current layer's mask was shown (None: not lit)
        self.dose_s: float | None = None  # the current layer's dose once black ended it
        self.sequence = None  # the board-bounded exposure's burst while it is in flight (drivers.client.Sequence)
        self.sequence_ends_s: float | None = None  # when the board will have switched the light off
        self.exposed_s: dict[int, float] = {}

    # ------------------------------------------------------------ the run
    def run(self, start_index: int = 0) -> dict:
        """Print layers ``start_index..n-1``; returns a summary. Raises what stopped it, after the safe stop."""
        layers = self.job.layers[start_index:]
        t0 = self.clock.monotonic()
        planned = []
        z = self.zstage.z_um
        for layer in layers:
            planned.append(planned_layer_s(self.job, layer, z))
            z = layer.z_um
        with Safety(self):
            if self.progress:
                self.progress(0, len(layers), sum(planned), "starting")
            for k, layer in enumerate(layers):
                self._between_layers(layer)
                self._layer(layer)
                self._report(k + 1, len(layers), planned, t0, layer)
            self.phase = "done"
            self.layer = None
            self.journal.append(jr.Completed(layers=len(self.job.layers)))
        return {"layers": len(layers), "elapsed_s": self.clock.monotonic() - t0, "stats": vars(self.client.stats)}

    def _report(self, done, total, planned, t0, layer):
        if not self.progress:
            return
        elapsed = self.clock.monotonic() - t0
        planned_done = sum(planned[:done])
        rest = sum(planned[done:])
        overhead = (elapsed - planned_done) / done if done else 0.0
        eta = rest + max(0.0, overhead) * (total - done)
        self.progress(done, total, eta, f"layer {layer.index} {layer.name} z={layer.z_um} um")

    def _check_controls(self):
        if self.controls.aborted:
            raise RunAborted(f"aborted by the operator ({self.controls.abort_reason})")

    def _between_layers(self, layer: Layer):
        self.layer = layer
        self._check_controls()
        if self.controls.paused:
            self.phase = "paused"
            self.journal.append(jr.Paused(before_layer=layer.index))
            log.warning("paused before layer %d (resume with r, abort with q)", layer.index)
            while self.controls.paused:
                self._check_controls()
                self.clock.sleep(0.2)
            self.journal.append(jr.Resumed(before_layer=layer.index))
        if layer.operator_step:
            self.phase = "operator"
            self.journal.append(jr.OperatorStep(layer=layer.index, text=layer.operator_step,
                                                answer="yes (--yes)" if self.yes else "asked"))
            if not self.yes:
                if self.prompt is None or not self.prompt(layer.operator_step):
                    raise RunAborted(f"the operator declined the step before layer {layer.index}: "
                                     f"{layer.operator_step!r}")
                self.journal.append(jr.OperatorDone(layer=layer.index))

    def _layer(self, layer: Layer):
        j = self.journal
        mask = self.job.load_mask(layer)  # before any motion: a changed file stops the run here
        j.append(jr.LayerBegin(layer=layer.index, z_um=layer.z_um, exposure_s=layer.exposure_s, mask=layer.mask))
        if layer.home_before:
            self.phase = "homing"
            j.append(jr.HomeStart(layer=layer.index))
            z = self.zstage.home()
            j.append(jr.Homed(layer=layer.index, z_um=z))
        self.phase = "moving"
        j.append(jr.Move(layer=layer.index, z_um=layer.z_um))
        self.zstage.move_to(layer.z_um)
        self.zstage.wait()
        self.phase = "verifying"
        reported = self.zstage.verify(layer.z_um)
        j.append(jr.AtZ(layer=layer.index, z_um=layer.z_um, reported_um=reported))
        self._check_controls()
        self.phase = "exposing"
        self.dose_s = None
        j.append(jr.ExposureStart(layer=layer.index))  # on disk before the light can be on
        if self.light.board_bounded:
            exposed = self._expose_bounded(layer, mask)
        else:
            exposed = self._expose_host_timed(layer, mask)
        j.append(jr.ExposureEnd(layer=layer.index, exposed_s=round(exposed, 6),
                                light="board-bounded" if self.light.board_bounded else "host-timed"))  # dose given
        # The exposure was silent on the wire: a board that rebooted meanwhile without saying 'start' (Klipper
        # restarts) shows only now, as a lost position. The layer is done only when the printer agrees.
        self.phase = "checking"
        try:
            self.zstage.verify(layer.z_um)
        except PrinterError as exc:
            if type(exc) is not PrinterError:
                raise  # a reset, a halt, a timeout: already says what happened
            raise PrinterError(f"after exposing layer {layer.index}: {exc} (did the board reset during the "
                               "exposure?)") from None
        self.exposed_s[layer.index] = exposed
        self.phase = "layer_done"
        j.append(jr.LayerDone(layer=layer.index, exposed_s=round(exposed, 6)))
        log.info("layer %d (%s) done: Z %d um, exposed %.3f s", layer.index, layer.name, layer.z_um, exposed)


    def _dose(self, mask, exposure_s: float, seq=None) -> float:
        """Show the mask for ``exposure_s`` on the injected clock, then black; returns the seconds it was shown.

        ``show()`` returns once the frame is on the output and ``black()`` once it is off, so the time between
        them, measured here, is the time the mask was lit. With the board's burst ``seq`` in flight, its replies
        are read meanwhile (a resend is served at once, a reset or halt stops the exposure at once), and a burst
        that ends before the exposure (the light off early) is an error.

        Raises
        ------
        PrinterError
            If the board ran its light-off before the exposure ended.
        """
        self.projector.show(mask)
        t_on = self.exposure_started = self.clock.monotonic()
        end = t_on + exposure_s
        while True:
            now = self.clock.monotonic()
            if now >= end:
                break
            self._check_controls()
            if seq is None:
                self.clock.sleep(min(EXPOSURE_SLICE_S, end - now))
            elif seq.wait(until=self._check_controls, by_s=end):
                raise PrinterError(f"the board ended its dwell {self.clock.monotonic() - t_on:.3f} s into the "
                                   f"{exposure_s} s exposure: the light went off early (the host read the light-on's "
                                   f"ok more than {EXPOSURE_GUARD_S} s late, or the firmware does not run "
                                   "G4 P<milliseconds>)")
        self.projector.black()
        self.dose_s = self.clock.monotonic() - t_on
        self.exposure_started = None
        return self.dose_s

    def _expose_host_timed(self, layer: Layer, mask) -> float:
        """Light on behind black, the mask for the exposure, black, light off: the host alone bounds the light."""
        self.light.on()  # behind black: neither the command's latency nor a lost ok changes the dose
        exposed = self._dose(mask, layer.exposure_s)
        self.light.off()
        return exposed

    def _expose_bounded(self, layer: Layer, mask) -> float:
        """Light-on, dwell and light-off in one burst; the mask while the board dwells; black ends the dose.

        Raises
        ------
        PrinterError
            If the light-on went unacknowledged within the window in every attempt (no dose was given).
        """
        dwell_ms = int(round((layer.exposure_s + EXPOSURE_GUARD_S) * 1000.0))
        commands = [self.light.on_gcode, f"G4 P{dwell_ms}", self.light.off_gcode]
        # An ok sooner than this after the burst is the light-on's: the dwell's cannot come before the dwell has
        # run. A later one may be the dwell's, the light-on's ok lost, and the light about to go off.
        window_s = layer.exposure_s + EXPOSURE_GUARD_S / 2
        for attempt in range(1, EXPOSURE_ATTEMPTS + 1):
            seq = self.sequence = self.client.sequence(commands, duration_s=dwell_ms / 1000.0)
            self.light.on_ = True  # from the moment the burst may have reached the board
            sent = self.clock.monotonic()
            self.sequence_ends_s = sent + dwell_ms / 1000.0
            seq.wait(until=lambda: self._check_controls() or seq.acknowledged(0)
                     or self.clock.monotonic() - sent > window_s)
            lit = seq.acknowledged(0) and self.clock.monotonic() - sent <= window_s
            # The dwell begins when the light-on is done: from its ok on, the light stays on for the exposure
            # and the guard, and the mask is shown for the exposure.
            exposed = self._dose(mask, layer.exposure_s, seq) if lit else None
            seq.wait(until=self._check_controls)  # the board's light-off, behind black
            self.light.on_ = False
            self.sequence = self.sequence_ends_s = None
            if exposed is not None:
                return exposed
            self.journal.append(jr.ExposureRetry(layer=layer.index, attempt=attempt,
                                                 reason=f"the light-on was not acknowledged within {window_s:.3f} s"))
            log.warning("layer %d: the light-on was not acknowledged within %.3f s: nothing was shown (attempt "
                        "%d of %d)", layer.index, window_s, attempt, EXPOSURE_ATTEMPTS)
        raise PrinterError(f"layer {layer.index}: the light-on ({self.light.on_gcode!r}) was not acknowledged "
                           f"in time in {EXPOSURE_ATTEMPTS} attempts (nothing was exposed): the board answers too "
                           "slowly or loses its oks")

    def partial_dose_s(self) -> float | None:
        """The current layer's dose so far: since its mask was shown, or what black ended; None if not lit."""
        if self.exposure_started is not None:
            return self.clock.monotonic() - self.exposure_started
        return self.dose_s if self.phase == "exposing" else None


class Safety:
    """On any exception out of the run: projector black, light off, motion stopped, journal ``stopped``.

    Each step is attempted even when an earlier one failed; the journal says which succeeded.
    """

    def __init__(self, runner: Runner):
        self.r = runner

    def __enter__(self):
        self.r.projector.black()
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            return False
        r = self.r
        done = {"projector_black": False, "light_off": False, "motion_stopped": False, "emergency_stop": False}
        try:
            r.projector.black()
            done["projector_black"] = True
        except BaseException as e:  # noqa: BLE001 - the safe stop must run to its end
            log.error("safe stop: projector black failed: %s", e)
        dose = r.partial_dose_s()  # black ended it
        client = r.client
        emergency = False
        done["motion_stopped"] = not (r.zstage.moving or r.phase in ("homing", "moving"))
        dwell_left = None
        if r.sequence is not None and not r.sequence.complete and client.state is not State.FAILED:
            # A board-bounded exposure is in flight: the board switches the light off when its dwell ends. Wait
            # for that when it is near (the link stays usable); otherwise stop the board now.
            dwell_left = max(0.0, r.sequence_ends_s - r.clock.monotonic())
            emergency = not (dwell_left <= STOP_WAIT_MAX_S and self._finish_sequence(dwell_left))
        elif client.state is not State.IDLE and client.state is not State.FAILED:
            # Interrupted mid-command (Ctrl-C): let the command in flight finish so the link is usable.
            client.settle(timeout_s=r.zstage.pending_s + 5.0 if r.phase in ("moving", "homing") else 5.0)
        if r.light.mode == "projector":
            done["light_off"] = done["projector_black"]
        elif client.state is State.IDLE and not emergency:
            try:
                r.light.off(timeout_s=5.0)
                done["light_off"] = True
            except BaseException as e:  # noqa: BLE001
                log.error("safe stop: light off failed: %s", e)
                emergency = True
        else:
            emergency = True  # a dead link: only the emergency stop can reach the light
        if not emergency and (r.zstage.moving or r.phase in ("homing", "moving")):
            # Stop motion. A layer move is short: waiting for it keeps the position (and a resume) valid;
            # anything longer, or a link that fails now, gets the emergency stop.
            if r.zstage.pending_s <= STOP_WAIT_MAX_S and client.state is State.IDLE:
                try:
                    r.zstage.wait()
                    done["motion_stopped"] = True
                except BaseException as e:  # noqa: BLE001
                    log.error("safe stop: waiting for the move failed: %s", e)
                    emergency = True
            else:
                emergency = True
        moving = r.zstage.moving or r.phase in ("homing", "moving")
        if emergency and isinstance(getattr(client, "_failure", None), PortError):
            # The link dropped: open it again and send the light-off as an unnumbered line, and M400 if a move
            # may be running (waiting for it keeps the position, so a resume stays possible). Should nothing
            # acknowledge them, rescue() sends M112.
            commands = ([r.light.off_gcode] if r.light.mode == "gcode" else []) + (["M400"] if moving else [])
            if r.sequence is not None and not r.sequence.complete:
                # The board may be dwelling with the light on: a light-off would wait behind the dwell, and the
                # link may drop again meanwhile. M112 acts on arrival (and an interrupted exposure cannot be
                # resumed anyway).
                commands = ["M112"]
            wait_s = 5.0 + (r.zstage.pending_s if r.phase == "moving" else
                            r.zstage.travel_s(None, r.zstage.home_um, r.zstage.home_feed_mm_min) * 1.5
                            if r.phase == "homing" else 0.0)
            outcome = client.rescue(commands, timeout_s=wait_s) if commands else "acknowledged"
            done["rescue"] = outcome
            done["light_off"] = outcome != "unreachable"
            done["emergency_stop"] = outcome == "emergency_stop"
            done["motion_stopped"] = outcome != "unreachable" or not moving
        elif emergency:
            client.emergency_stop()
            done["emergency_stop"] = True
            done["motion_stopped"] = True
        exposed = None if dose is None else round(dose, 6)
        if dwell_left is not None:
            done["board_dwell_left_s"] = round(dwell_left, 3)
        r.sequence = r.sequence_ends_s = None
        layer = r.layer.index if r.layer is not None else None
        try:
            r.journal.append(jr.Stopped.after(exc, layer=layer, phase=r.phase, partial_exposure_s=exposed, **done))
        except BaseException as e:  # noqa: BLE001
            log.error("safe stop: could not write the journal: %s", e)
        log.error("stopped at layer %s (%s): %s", layer, r.phase, exc)
        return False

    def _finish_sequence(self, dwell_left_s: float) -> bool:
        """Wait for the board to run the rest of the exposure's burst (its dwell, then its light-off); True if it
        did, within the dwell left, the client's margin and its probes for a lost ok. Never raises."""
        r = self.r
        c = r.client
        give_up = r.clock.monotonic() + dwell_left_s + c.margin_s + c.probes * c.probe_timeout_s
        try:
            return r.sequence.wait(until=lambda: r.clock.monotonic() > give_up)
        except BaseException as e:  # noqa: BLE001 - the safe stop must run to its end
            log.error("safe stop: waiting for the board's light-off failed: %s", e)
            return False


@dataclass(frozen=True)
class ResumePlan:
    next_index: int
    expected_z_um: tuple[int, ...]  # the positions the stage may be at (the last layer's, or a move's target)


def plan_resume(records: list[jr.Record], job: Job) -> ResumePlan:
    """Decide from a run's journal whether it can continue, and from which layer.

    Parameters
    ----------
    records : list of Record
        The run's journal (:func:`drivers.journal.read_records`).
    job : Job
        The run's job, loaded again.

    Raises
    ------
    ResumeRefused
        With the reason: another job, already complete, a board reset or emergency stop, an exposure that was
        interrupted (continuing would expose that layer twice or leave it short), a homing that never finished.
    """
    if not records or not isinstance(records[0], jr.RunStart):
        raise ResumeRefused(f"the journal has no {jr.RunStart.EVENT} record: not a run folder of fab print")
    if records[0].job_sha256 != job.sha256:
        raise ResumeRefused("job.yaml changed since the run started (its sha256 differs): resuming would mix "
                            "two jobs")
    done, started = set(), set()
    last_z = None
    in_move = None
    homing = None
    for rec in records:
        match rec:
            case jr.Completed():
                raise ResumeRefused("the run already completed: nothing to resume")
            case jr.BoardResetSeen() | jr.Stopped(error=BoardReset.__name__):
                raise ResumeRefused("the printer reset during the run: the stage's position is lost "
                                    "(home and start a new run)")
            case jr.Stopped(emergency_stop=True):
                raise ResumeRefused(f"the run ended with an emergency stop (M112) at layer {rec.layer} "
                                    f"({rec.phase}): the firmware must restart and the position is lost")
            case jr.ExposureStart():
                started.add(rec.layer)
            case jr.LayerDone() | jr.ExposureEnd():
                # ExposureEnd: the dose was given and the light is off; only the position check after it is
                # missing, and the resume checks the position anyway.
                done.add(rec.layer)
                last_z = job.layers[rec.layer].z_um
                in_move = None
            case jr.HomeStart():
                homing = rec.layer
            case jr.Homed():
                homing = None
                last_z = rec.z_um
            case jr.Move():
                in_move = rec.z_um
            case jr.AtZ():
                last_z, in_move = rec.z_um, None
    for index in sorted(started):
        if index not in done:
            raise ResumeRefused(f"layer {index} was interrupted during its exposure: exposing it again would "
                                "expose it twice, skipping it would leave it short; start a new run")
    next_index = max(done) + 1 if done else 0
    if done != set(range(next_index)):
        raise ResumeRefused(f"the journal's finished layers are not 0..{next_index - 1}: {sorted(done)}")
    if next_index >= len(job.layers):
        raise ResumeRefused("every layer is done: nothing to resume")
    nxt = job.layers[next_index]
    if homing is not None and not nxt.home_before:
        raise ResumeRefused(f"homing before layer {homing} never finished, and layer {next_index} does not home")
    if last_z is None and not nxt.home_before:
        raise ResumeRefused("the stage was never homed in this run")
    candidates = tuple(z for z in (last_z, in_move) if z is not None)
    return ResumePlan(next_index, candidates)
