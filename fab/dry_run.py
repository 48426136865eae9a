"""A dry run's check: what the simulated board physically did (its ledger) against the job.

:func:`simulated_printer` builds the board like the job's machine; after the run, :func:`ledger_problems` says
how the doses it gave differ from the job's: each layer must receive exactly one, at its Z, without motion,
through its mask, for its exposure time. A dose is where the light was on while the layer's mask was on the
projector (:func:`doses`), or, when the projector's image is the light, the time the mask was shown
(:func:`frame_doses`).
"""

from __future__ import annotations

import hashlib
import json
import pathlib

import sim
from drivers.errors import JobError
from drivers.job import load_job
from drivers.projector import read_record


def simulated_printer(job_dir, *, dialect: str = "marlin", faults: str = "", seed: int = 0):
    """A simulated board built like the job's machine: its Z travel and its light commands.

    Parameters
    ----------
    job_dir : path
        The job (its job.yaml is read for the machine; the masks are checked when it is printed).
    dialect, faults, seed
        As :class:`sim.Simulator` takes them (``fab print --dialect/--faults/--seed``).

    Returns
    -------
    sim.Simulator

    Raises
    ------
    JobError
        If the job cannot be read, or the faults or dialect are not the simulator's.
    """
    job = load_job(job_dir, check_masks=False)
    z = job.z_stage
    machine = {"z_min_mm": z.min_um / 1000.0, "z_max_mm": z.max_um / 1000.0}
    if job.light.mode == "gcode":
        machine["light_on"] = (job.light.on_gcode.split()[0].upper(),)
        machine["light_off"] = (job.light.off_gcode.split()[0].upper(),)
    try:
        config = sim.FirmwareConfig(**machine)
        return sim.Simulator(dialect=dialect, faults=faults, seed=seed, config=config)
    except sim.SimError as exc:
        raise JobError(f"--faults/--dialect: {exc}") from None


def frame_doses(frames, ledger) -> list[dict]:
    """What the resin received when the projector's image is the light (``light.mode: projector``): every layer
    frame (kind ``frame``, an all-black mask too), for as long as it was shown, at the plate's height then.

    Parameters
    ----------
    frames : list of dict
        From :func:`drivers.projector.read_record`.
    ledger : sim.Ledger
        For the plate's height (:meth:`~sim.ledger.Ledger.z_at`) and motion (``moved_between``) meanwhile.

    Returns
    -------
    list of dict
        ``{"sha256", "z_um", "seconds", "moved"}`` in time order.
    """
    out = []
    for frame in frames:
        if frame["kind"] != "frame":
            continue
        end = frame["end_s"] if frame["end_s"] is not None else float("inf")
        out.append({"sha256": frame["sha256"], "z_um": ledger.z_at(frame["start_s"]),
                    "seconds": end - frame["start_s"], "moved": ledger.moved_between(frame["start_s"], end)})
    return out


def doses(light_intervals, frames) -> list[dict]:
    """What the resin received: each overlap of a light-on interval with a layer frame on the projector (an
    all-black mask too: its layer was exposed, through a mask that lets nothing through).

    Parameters
    ----------
    light_intervals : list of sim.LightInterval
        From the simulator's ledger (``t_on``, ``t_off`` or None, ``z_on_um``, ``moved``).
    frames : list of dict
        From :func:`drivers.projector.read_record` (``kind``, ``sha256``, ``start_s``, ``end_s`` or None).

    Returns
    -------
    list of dict
        ``{"sha256", "z_um", "seconds", "moved"}`` in time order; a light on behind a black frame gives none.
    """
    out = []
    for light in light_intervals:
        l_end = light.t_off if light.t_off is not None else float("inf")
        for frame in frames:
            if frame["kind"] != "frame":
                continue
            f_end = frame["end_s"] if frame["end_s"] is not None else float("inf")
            overlap = min(l_end, f_end) - max(light.t_on, frame["start_s"])
            if overlap > 1e-6:
                out.append({"sha256": frame["sha256"], "z_um": light.z_on_um, "seconds": overlap,
                            "moved": light.moved})
    return out


def ledger_problems(run_dir, ledger, tolerance_s: float = 0.01) -> list[str]:
    """How what the board did (the simulator's ledger) differs from the job; empty when they agree.

    The dose of a layer is the time its mask was on the projector while the light was on (:func:`doses`), or,
    when the projector's image is the light, the time its mask was shown (:func:`frame_doses`): each layer must
    receive exactly one, at its Z, without motion, for its exposure time.
    """
    run_dir = pathlib.Path(run_dir)
    meta = json.loads((run_dir / "run.json").read_text())
    job = load_job(meta["job_dir"], check_masks=False)
    frames = read_record(run_dir / "frames")
    if job.light.mode == "projector":
        received = frame_doses(frames, ledger)
    else:
        received = doses(ledger.light_intervals(), frames)
    problems = []
    if ledger.light_is_on():
        problems.append("the light is still on")
    if len(received) != len(job.layers):
        problems.append(f"{len(received)} doses for {len(job.layers)} layers")
    for layer, dose in zip(job.layers, received):
        if dose["sha256"] != hashlib.sha256(job.load_mask(layer).tobytes()).hexdigest():
            problems.append(f"layer {layer.index}: dose {layer.index} was given through another mask")
        if dose["z_um"] != layer.z_um:
            problems.append(f"layer {layer.index}: exposed at Z {dose['z_um']} um, planned {layer.z_um} um")
        if dose["moved"]:
            problems.append(f"layer {layer.index}: the plate moved while the light was on")
        if abs(dose["seconds"] - layer.exposure_s) > tolerance_s:
            problems.append(f"layer {layer.index}: exposed {dose['seconds']:.4f} s, planned {layer.exposure_s} s")
    return problems
