"""Whether a stopped run can go on, and from which layer: decided from its journal and its job alone."""

from __future__ import annotations

from dataclasses import dataclass

from drivers import journal as jr
from drivers.errors import BoardReset, ResumeRefused
from drivers.job import Job


@dataclass(frozen=True)
class ResumePlan:
    """Where a resume starts: the next layer, and where the stage may be (the journal's last position)."""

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
