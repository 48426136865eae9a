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

Operator steps are prompts; pause takes effect between layers, abort at once. :class:`drivers.safe_stop.Safety`
makes the shutdown rule true on any failure or interruption: the projector goes black first, then the light off,
then motion stops, then the journal records where the run stopped. Whether a stopped run can go on is
:func:`drivers.resume.plan_resume`'s to say.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

from drivers import journal as jr
from drivers.controls import Controls
from drivers.errors import PrinterError, RunAborted
from drivers.job import Job, Layer
from drivers.journal_file import Journal
from drivers.options import Operator
from drivers.phase import Phase
from drivers.safe_stop import Safety

if TYPE_CHECKING:
    from drivers.client import GcodeClient
    from drivers.clock import Clock
    from drivers.projector import Projector
    from drivers.zstage import ZStage

log = logging.getLogger(__name__)

EXPOSURE_SLICE_S = 0.25  # how often an exposure looks at the abort flag
LIGHT_COMMAND_TIMEOUT_S = 1.0  # light commands are instant: a lost ok is found (and probed for) quickly
# A board-bounded exposure dwells the exposure plus this guard: the host's black, not the board's light-off, ends
# the dose, even when the host reads the light-on's ok (and so shows the mask) late by up to this (a busy host).
# It costs as much print time per layer.
EXPOSURE_GUARD_S = 0.5
EXPOSURE_ATTEMPTS = 5  # attempts whose light-on was not acknowledged in time (each gives no dose) before giving up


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


@dataclass(frozen=True)
class Devices:
    """What a run drives, connected and ready, and the clock that times it.

    Attributes
    ----------
    client : GcodeClient
        Connected: the handshake is done.
    zstage : ZStage
        Prepared (absolute positioning); homed or adopted on a resume.
    projector : Projector
        Open, and black.
    clock : Clock
        The run's: the client's deadlines and the exposures are timed on it.
    """

    client: GcodeClient
    zstage: ZStage
    projector: Projector
    clock: Clock


class Runner:
    """Runs a checked job on connected devices, writing the journal as it goes.

    Parameters
    ----------
    job : Job
    devices : Devices
    journal : Journal
    operator : Operator
        ``--yes``, the prompt for operator steps (False aborts), pause/abort controls, the progress display.
    """

    def __init__(self, job: Job, devices: Devices, journal: Journal, operator: Operator = Operator()):
        self.job = job
        self.client = devices.client
        self.zstage = devices.zstage
        self.projector = devices.projector
        self.clock = devices.clock
        self.journal = journal
        self.operator = operator
        self.controls = operator.controls or Controls()
        self.light = Light(job, self.client)
        self.phase = Phase.IDLE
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
            if self.operator.progress:
                self.operator.progress(0, len(layers), sum(planned), "starting")
            for k, layer in enumerate(layers):
                self._between_layers(layer)
                self._layer(layer)
                self._report(k + 1, len(layers), planned, t0, layer)
            self.phase = Phase.DONE
            self.layer = None
            self.journal.append(jr.Completed(layers=len(self.job.layers)))
        return {"layers": len(layers), "elapsed_s": self.clock.monotonic() - t0, "stats": vars(self.client.stats)}

    def _report(self, done, total, planned, t0, layer):
        if not self.operator.progress:
            return
        elapsed = self.clock.monotonic() - t0
        planned_done = sum(planned[:done])
        rest = sum(planned[done:])
        overhead = (elapsed - planned_done) / done if done else 0.0
        eta = rest + max(0.0, overhead) * (total - done)
        self.operator.progress(done, total, eta, f"layer {layer.index} {layer.name} z={layer.z_um} um")

    def _check_controls(self):
        if self.controls.aborted:
            raise RunAborted(f"aborted by the operator ({self.controls.abort_reason})")

    def _between_layers(self, layer: Layer):
        self.layer = layer
        self._check_controls()
        if self.controls.paused:
            self.phase = Phase.PAUSED
            self.journal.append(jr.Paused(before_layer=layer.index))
            log.warning("paused before layer %d (resume with r, abort with q)", layer.index)
            while self.controls.paused:
                self._check_controls()
                self.clock.sleep(0.2)
            self.journal.append(jr.Resumed(before_layer=layer.index))
        if layer.operator_step:
            self.phase = Phase.OPERATOR
            self.journal.append(jr.OperatorStep(layer=layer.index, text=layer.operator_step,
                                                answer="yes (--yes)" if self.operator.yes else "asked"))
            if not self.operator.yes:
                if self.operator.prompt is None or not self.operator.prompt(layer.operator_step):
                    raise RunAborted(f"the operator declined the step before layer {layer.index}: "
                                     f"{layer.operator_step!r}")
                self.journal.append(jr.OperatorDone(layer=layer.index))

    def _layer(self, layer: Layer):
        j = self.journal
        mask = self.job.load_mask(layer)  # before any motion: a changed file stops the run here
        j.append(jr.LayerBegin(layer=layer.index, z_um=layer.z_um, exposure_s=layer.exposure_s, mask=layer.mask))
        if layer.home_before:
            self.phase = Phase.HOMING
            j.append(jr.HomeStart(layer=layer.index))
            z = self.zstage.home()
            j.append(jr.Homed(layer=layer.index, z_um=z))
        self.phase = Phase.MOVING
        j.append(jr.Move(layer=layer.index, z_um=layer.z_um))
        self.zstage.move_to(layer.z_um)
        self.zstage.wait()
        self.phase = Phase.VERIFYING
        reported = self.zstage.verify(layer.z_um)
        j.append(jr.AtZ(layer=layer.index, z_um=layer.z_um, reported_um=reported))
        self._check_controls()
        self.phase = Phase.EXPOSING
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
        self.phase = Phase.CHECKING
        try:
            self.zstage.verify(layer.z_um)
        except PrinterError as exc:
            if type(exc) is not PrinterError:
                raise  # a reset, a halt, a timeout: already says what happened
            raise PrinterError(f"after exposing layer {layer.index}: {exc} (did the board reset during the "
                               "exposure?)") from None
        self.exposed_s[layer.index] = exposed
        self.phase = Phase.LAYER_DONE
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
        return self.dose_s if self.phase is Phase.EXPOSING else None
