"""The safe stop of a run (:class:`Safety`): on any failure or interruption the projector goes black first, then
the light off, then motion stops, then the journal records where the run stopped (:class:`drivers.journal.Stopped`).

A board-bounded exposure in flight is let run to its light-off when its dwell is near, and stopped with ``M112``
otherwise; a link that dropped is opened again for the light-off (:func:`rescue`).
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from drivers import gcode, journal as jr
from drivers.errors import PortError
from drivers.gcode import Kind
from drivers.link import State
from drivers.phase import Phase

if TYPE_CHECKING:
    from drivers.client import GcodeClient
    from drivers.runner import Runner

log = logging.getLogger(__name__)

STOP_WAIT_MAX_S = 10.0  # a safe stop waits for a move or a board's dwell shorter than this; longer ones get M112


class Safety:
    """On any exception out of the run: projector black, light off, motion stopped, journal ``stopped``.

    Each step is attempted even when an earlier one failed; the journal says which succeeded.
    """

    def __init__(self, runner: "Runner"):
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
        done["motion_stopped"] = not (r.zstage.moving or r.phase.moves)
        dwell_left = None
        if r.sequence is not None and not r.sequence.complete and client.state is not State.FAILED:
            # A board-bounded exposure is in flight: the board switches the light off when its dwell ends. Wait
            # for that when it is near (the link stays usable); otherwise stop the board now.
            dwell_left = max(0.0, r.sequence_ends_s - r.clock.monotonic())
            emergency = not (dwell_left <= STOP_WAIT_MAX_S and self._finish_sequence(dwell_left))
        elif client.state is not State.IDLE and client.state is not State.FAILED:
            # Interrupted mid-command (Ctrl-C): let the command in flight finish so the link is usable.
            client.settle(timeout_s=r.zstage.pending_s + 5.0 if r.phase.moves else 5.0)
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
        if not emergency and (r.zstage.moving or r.phase.moves):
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
        moving = r.zstage.moving or r.phase.moves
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
            wait_s = 5.0 + (r.zstage.pending_s if r.phase is Phase.MOVING else
                            r.zstage.travel_s(None, r.zstage.home_um, r.zstage.home_feed_mm_min) * 1.5
                            if r.phase is Phase.HOMING else 0.0)
            outcome = rescue(client, commands, timeout_s=wait_s) if commands else "acknowledged"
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
            r.journal.append(jr.Stopped.after(exc, layer=layer, phase=r.phase.value,
                                              partial_exposure_s=exposed, **done))
        except BaseException as e:  # noqa: BLE001
            log.error("safe stop: could not write the journal: %s", e)
        log.error("stopped at layer %s (%s): %s", layer, r.phase.value, exc)
        return False

    def _finish_sequence(self, dwell_left_s: float) -> bool:
        """Wait for the board to run the rest of the exposure's burst (its dwell, then its light-off); True if it
        did, within the dwell left, the client's margin and its probes for a lost ok. Never raises."""
        r = self.r
        o = r.client.options
        give_up = r.clock.monotonic() + dwell_left_s + o.margin_s + o.probes * o.probe_timeout_s
        try:
            return r.sequence.wait(until=lambda: r.clock.monotonic() > give_up)
        except BaseException as e:  # noqa: BLE001 - the safe stop must run to its end
            log.error("safe stop: waiting for the board's light-off failed: %s", e)
            return False


def rescue(client: GcodeClient, commands: list[str], *, timeout_s: float = 3.0) -> str:
    """After the link failed (a disconnect): open the port again and send ``commands`` unnumbered.

    For the safe stop only (the light off, an emergency stop): Marlin accepts a line without number and
    checksum. A board that resets on the reopen (DTR) comes up with the light off, which is as good. When the
    commands go unacknowledged, ``M112`` follows (the emergency parser acts even on a hung firmware).

    The oks are no proof: a line that was out when the link failed may be answered after the reopen (a busy
    board answers the exposure's light-on late), and its ok would pass for the light-off's. So ``M115`` follows
    the commands as a fence, as in :meth:`drivers.client.GcodeClient._resync`: the board runs lines in order, and
    its ``FIRMWARE_NAME`` line, which no line of a run asks for, comes only after ``commands`` have run.

    Returns
    -------
    str
        ``"acknowledged"``, ``"rebooted"``, ``"emergency_stop"`` (M112 sent on the new port), or
        ``"unreachable"`` (also when the client has no ``reopen``). Never raises.
    """
    if client.reopen is None:
        return "unreachable"
    io = client.io
    try:
        try:
            io.port.close()
        except Exception:  # noqa: BLE001
            pass
        io.replace_port(client.reopen())
        for command in commands + ["M115"]:
            io.write([command], what=f"sending {command!r}")
        deadline = client.clock.monotonic() + timeout_s
        while client.clock.monotonic() < deadline:
            text = io.read_line()
            if text is None:
                continue
            kind = gcode.parse_reply(text).kind
            if kind is Kind.START:
                return "rebooted"
            if kind is Kind.FATAL:
                return "emergency_stop" if "M112" in commands else "acknowledged"
            if "FIRMWARE_NAME" in text:
                return "acknowledged"
        io.write(["M112"], what="sending M112")
        return "emergency_stop"
    except Exception as exc:  # noqa: BLE001 - the link is gone for good
        log.error("could not reach the printer again: %s", exc)
        return "unreachable"
