"""The run's option groups refuse a value they cannot work with, naming the field."""

import pytest

from drivers.options import ClientOptions, ConnectOptions, Connection, RunOptions


@pytest.mark.parametrize("build, message", [
    (lambda: ClientOptions(margin_s=-1.0), "ClientOptions.margin_s must be a number >= 0, got -1.0"),
    (lambda: ClientOptions(probes=1.5), "ClientOptions.probes must be a whole number >= 0, got 1.5"),
    (lambda: ClientOptions(history=True), "ClientOptions.history must be a whole number >= 0, got True"),
    (lambda: ConnectOptions(settle_s=float("nan")), "ConnectOptions.settle_s must be a number >= 0, got nan"),
    (lambda: Connection("sim://x", baud=0), "Connection.baud must be a whole number > 0, got 0"),
    (lambda: Connection("sim://x", baud=9600.0), "Connection.baud must be a whole number > 0, got 9600.0"),
])
def test_a_bad_option_is_refused_by_name(build, message):
    with pytest.raises(ValueError) as e:
        build()
    assert str(e.value) == message


def test_the_defaults_are_the_client_s_and_a_resume_takes_everything_from_its_folder():
    options = RunOptions(clock=object())
    assert options.connection.port_url is None and options.connection.baud is None
    assert options.projector_spec is None and not options.operator.yes and dict(options.config) == {}
    assert ClientOptions().probes == 2 and ConnectOptions().query_capabilities
    assert Connection("sim://x", baud=115200, client=ClientOptions(probes=0)).client.probes == 0
