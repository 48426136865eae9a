"""The options of a print run, grouped by what they are about.

- :class:`ClientOptions`: the G-code client's timing (deadlines, probes, resends);
- :class:`ConnectOptions`: the handshake's (the boot banner, ``M115``);
- :class:`Connection`: where the printer is (port URL, baud) and how to reach it (the two above, the port opener);
- :class:`Operator`: the operator's side (``--yes``, the prompt, pause/abort controls, the progress display);
- :class:`RunOptions`: one run: the clock, the connection, the projector, the operator, and the configuration
  recorded in the run folder.

Each is a frozen dataclass, checked when built.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from drivers.clock import Clock
from drivers.controls import Controls
from drivers.port import open_port


def _check(options, *, counts: tuple[str, ...] = (), positive: tuple[str, ...] = ()) -> None:
    """Every number of ``options`` is >= 0 (> 0 for the ``positive`` ones, whole for the ``counts``); None is
    left alone (a default from elsewhere).

    Raises
    ------
    ValueError
        Naming the field and its value.
    """
    for f in dataclasses.fields(options):
        value = getattr(options, f.name)
        if value is None or (isinstance(value, bool) and f.name not in counts):
            continue
        if f.name in counts and (isinstance(value, bool) or not isinstance(value, int)):
            ok = False
        elif not isinstance(value, (int, float)):
            continue
        else:
            ok = value > 0 if f.name in positive else value >= 0
        if not ok:
            what = ("a whole number" if f.name in counts else "a number") + (" > 0" if f.name in positive else " >= 0")
            raise ValueError(f"{type(options).__name__}.{f.name} must be {what}, got {value!r}")


@dataclass(frozen=True)
class ClientOptions:
    """The timing of :class:`drivers.client.GcodeClient`.

    Attributes
    ----------
    margin_s : float
        Added to every command's expected duration to make its deadline.
    keepalive_s : float
        How far a ``busy:`` keep-alive pushes the deadline out.
    resend_limit : int
        Resend requests of one line tolerated before :class:`drivers.errors.ResendLoop`.
    probes : int
        ``M105`` probes sent after a deadline passes before :class:`drivers.errors.PrinterTimeout`.
    probe_timeout_s : float
        Deadline of each probe.
    resend_grace_s : float
        How long to wait for the ``ok`` that follows a ``Resend:`` before resending anyway.
    data_grace_s : float
        After an answer that came behind its ``ok``: how long the line must stay quiet before the answer counts
        as complete (``M115``'s ``Cap:`` lines follow its name), and the time an extra ``ok`` is taken as stale.
    history : int
        Sent lines kept for resends.
    """

    margin_s: float = 5.0
    keepalive_s: float = 10.0
    resend_limit: int = 10
    probes: int = 2
    probe_timeout_s: float = 5.0
    resend_grace_s: float = 1.0
    data_grace_s: float = 0.25
    history: int = 64

    def __post_init__(self):
        _check(self, counts=("resend_limit", "probes", "history"))


@dataclass(frozen=True)
class ConnectOptions:
    """The handshake of :meth:`drivers.client.GcodeClient.connect`.

    Attributes
    ----------
    boot_wait_s : float
        With no banner at all, this much silence ends the wait for one.
    settle_s : float
        After a banner, this much silence ends it.
    max_wait_s : float
        The longest the banner is waited for.
    query_capabilities : bool
        Read ``M115`` (it also fences off the oks of lines a dead host left in the board).
    """

    boot_wait_s: float = 2.0
    settle_s: float = 0.5
    max_wait_s: float = 10.0
    query_capabilities: bool = True

    def __post_init__(self):
        _check(self)


@dataclass(frozen=True)
class Connection:
    """Where the printer is and how to reach it.

    Attributes
    ----------
    port_url : str or None
        For :func:`serial.serial_for_url`: ``/dev/ttyACM0``, ``spy:///dev/ttyACM0``, ``sim://...``. None on a
        resume: the run folder's.
    baud : int or None
        None: the job's ``serial.baud`` (on a resume, the run folder's).
    client : ClientOptions
    connect : ConnectOptions
    opener : callable(url, baud) -> port
        :func:`drivers.port.open_port` unless a caller (a test, an embedding) supplies its own port.
    """

    port_url: str | None = None
    baud: int | None = None
    client: ClientOptions = ClientOptions()
    connect: ConnectOptions = ConnectOptions()
    opener: Callable[[str, int], Any] = open_port

    def __post_init__(self):
        _check(self, counts=("baud",), positive=("baud",))


@dataclass(frozen=True)
class Operator:
    """The operator's side of a run.

    Attributes
    ----------
    yes : bool
        Answer every operator step with yes (dry runs, CI); ``prompt`` is then not called.
    prompt : callable(str) -> bool, or None
        Asks the operator to do a step; False (or no prompt) aborts the run there.
    controls : Controls or None
        Pause, resume and abort from another thread or a signal handler.
    progress : callable(done: int, total: int, eta_s: float | None, detail: str), or None
        Called before the first layer and after each one.
    """

    yes: bool = False
    prompt: Callable[[str], bool] | None = None
    controls: Controls | None = None
    progress: Callable[[int, int, float | None, str], None] | None = None


@dataclass(frozen=True)
class RunOptions:
    """One print run, new or resumed (:func:`drivers.session.print_job`, :func:`drivers.session.resume_job`).

    Attributes
    ----------
    clock : Clock
        The run's clock: :class:`drivers.clock.RealClock`, or the simulator's virtual one in dry runs.
    connection : Connection
    projector_spec : str or None
        ``record:DIR``, ``record:@run`` (``RUN_DIR/frames``), ``fb:/dev/fbN``, ``window:N``. None on a resume:
        the run folder's.
    operator : Operator
    config : mapping
        Recorded in ``run.json`` and ``run.log`` as the run's configuration (the CLI's options).
    """

    clock: Clock
    connection: Connection = Connection()
    projector_spec: str | None = None
    operator: Operator = Operator()
    config: Mapping[str, Any] = field(default_factory=dict)
