"""Which ``sim://NAME`` is which :class:`~sim.simulator.Simulator`, and the ``sim://`` URL grammar.

``sim://NAME`` names a simulator made with :func:`open_url`; ``sim://NAME?dialect=..&faults=..&seed=..`` makes
one on first open and registers it under NAME, so reopening the same NAME reaches the same board and
:func:`lookup` hands the caller its clock and ledger.
"""

from __future__ import annotations

import difflib
import itertools
import threading
import urllib.parse

import serial

from sim.errors import SimError
from sim.firmware_config import FirmwareConfig, config_from_strings
from sim.simulator import Simulator, make_clock

__all__ = ["register", "open_url", "lookup", "forget", "simulator_for_url", "URL_OPTIONS"]

URL_OPTIONS = ("dialect", "faults", "seed", "advanced_ok", "reset_on_open", "clock")
# every FirmwareConfig field is an option too: sim://x?z_max_mm=120&light_on=M3&light_off=M5
CONFIG_OPTIONS = tuple(FirmwareConfig.__dataclass_fields__)

_lock = threading.Lock()
_sims: dict[str, Simulator] = {}
_options: dict[str, dict[str, str]] = {}  # what a URL-made simulator was made with: reopening it may repeat them
_ids = itertools.count(1)


def register() -> None:
    """Make ``serial.serial_for_url("sim://...")`` work (idempotent)."""
    if "sim" not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append("sim")


def open_url(simulator: Simulator, name: str | None = None) -> str:
    """Register ``simulator`` and return its URL, ``sim://<name>`` (default a fresh ``sim-<k>``); registers the
    URL scheme too."""
    register()
    with _lock:
        if name is None:
            name = f"sim-{next(_ids)}"
            while name in _sims:
                name = f"sim-{next(_ids)}"
        _check_name(name)
        if name in _sims and _sims[name] is not simulator:
            raise SimError(f"sim://{name} is already a different simulator")
        _sims[name] = simulator
    return f"sim://{name}"


def lookup(url_or_name: str) -> Simulator:
    """The simulator behind ``sim://NAME`` (or NAME).

    Raises
    ------
    SimError
        If no simulator has that name.
    """
    name = _split(url_or_name)[0] if "://" in url_or_name else url_or_name
    with _lock:
        if name not in _sims:
            raise SimError(f"no simulator is registered as sim://{name}")
        return _sims[name]


def forget(url_or_name: str) -> None:
    """Drop a registered simulator (tests that make many call this to free them)."""
    name = _split(url_or_name)[0] if "://" in url_or_name else url_or_name
    with _lock:
        _sims.pop(name, None)
        _options.pop(name, None)


def _check_name(name: str) -> None:
    if not name or any(c in name for c in "/?#&= "):
        raise SimError(f"bad simulator name {name!r}: use letters, digits, '-', '_', '.'")


def _split(url: str) -> tuple[str, dict[str, str]]:
    parts = urllib.parse.urlsplit(url)
    if parts.scheme.lower() != "sim":
        raise SimError(f"not a sim:// URL: {url!r}")
    name = (parts.netloc + parts.path).strip("/")
    try:
        pairs = urllib.parse.parse_qsl(parts.query, keep_blank_values=True, strict_parsing=bool(parts.query))
    except ValueError:
        raise SimError(f"bad query in {url!r}: expected key=value&key=value") from None
    options: dict[str, str] = {}
    for k, v in pairs:
        if k not in URL_OPTIONS + CONFIG_OPTIONS:
            near = difflib.get_close_matches(k, URL_OPTIONS + CONFIG_OPTIONS, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else f" (known: {', '.join(URL_OPTIONS + CONFIG_OPTIONS)})"
            raise SimError(f"unknown option {k!r} in {url!r}{hint}")
        if k in options:
            raise SimError(f"option {k!r} given twice in {url!r}")
        options[k] = v
    return name, options


def _flag(key: str, value: str) -> bool:
    if value.lower() in ("1", "true", "yes", "on", ""):
        return True
    if value.lower() in ("0", "false", "no", "off"):
        return False
    raise SimError(f"option {key}={value!r} must be 0 or 1")


def simulator_for_url(url: str) -> Simulator:
    """The simulator a ``sim://`` URL names, made and registered on first use.

    Raises
    ------
    SimError
        Bad URL or option; options given for a NAME that already exists.
    """
    name, options = _split(url)
    if not name:
        name = "default"
    _check_name(name)
    with _lock:
        existing = _sims.get(name)
        if existing is not None:
            if options and _options.get(name) != options:
                raise SimError(f"sim://{name} already exists with other options; open it without options "
                               f"or with the ones it was made with (got {', '.join(options)}), or use another name")
            return existing
        kwargs = {}
        if "dialect" in options:
            kwargs["dialect"] = options["dialect"]
        if "faults" in options:
            kwargs["faults"] = options["faults"]
        if "seed" in options:
            try:
                kwargs["seed"] = int(options["seed"])
            except ValueError:
                raise SimError(f"option seed={options['seed']!r} is not an integer") from None
        for key in ("advanced_ok", "reset_on_open"):
            if key in options:
                kwargs[key] = _flag(key, options[key])
        if "clock" in options:
            kwargs["clock"] = make_clock(options["clock"])
        settings = {k: v for k, v in options.items() if k in CONFIG_OPTIONS}
        if settings:
            kwargs["config"] = config_from_strings(settings)
        sim = Simulator(**kwargs)
        _sims[name] = sim
        _options[name] = options
        return sim
