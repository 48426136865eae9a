"""A hypothesis state machine over the client and the scripted firmware: whatever faults hit the lines,
every command the client reports done was executed by the firmware exactly once, in order, and the link ends
idle; a fault it cannot survive fails the link loudly (never silently)."""

from hypothesis import settings, strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from driver_fakes import FakeClock, FakePort, MiniMarlin
from drivers.client import GcodeClient, State
from drivers.errors import PrinterError

COMMANDS = ["G90", "M105", "M400", "G1 Z1.000 F60", "G1 Z0.500 F60", "M106 S255", "M107", "G4 P100"]
RECOVERABLE = ["drop", "corrupt", "lose_ok", "resend_no_ok", "busy:3"]


class ClientMachine(RuleBasedStateMachine):
    def __init__(self):
        super().__init__()
        self.clock = FakeClock()
        self.fw = MiniMarlin(self.clock)
        self.client = GcodeClient(FakePort(self.fw), self.clock)
        self.client.connect()
        self.client.command("G28 Z", duration_s=5)
        self.base = len(self.fw.received)
        self.done = []  # commands the client reported done
        self.failed = False

    @precondition(lambda self: not self.failed)
    @rule(command=st.sampled_from(COMMANDS), fault=st.none() | st.sampled_from(RECOVERABLE))
    def send(self, command, fault):
        if fault:
            self.fw.script[self.fw.count + 1] = fault
        duration = 1.0 if command.startswith(("G1", "M400", "G4")) else 0.0
        self.client.command(command, duration_s=duration)
        self.done.append(command)

    @precondition(lambda self: not self.failed)
    @rule(fault=st.sampled_from(["silence", "halt", "reset"]))
    def fatal(self, fault):
        self.fw.script[self.fw.count + 1] = fault
        try:
            self.client.command("M105")
        except PrinterError:
            self.failed = True
        assert self.failed and self.client.state is State.FAILED

    @rule()
    def wait(self):
        self.clock.sleep(1.0)

    @invariant()
    def executed_exactly_once_in_order(self):
        executed = self.fw.received[self.base:]
        probes = self.client.stats.probes  # M105 probes are lines the client adds on its own
        expected = [c for c in self.done if c != "M105"]
        assert [c for c in executed if c != "M105"] == expected
        assert executed.count("M105") >= self.done.count("M105")
        assert executed.count("M105") <= self.done.count("M105") + probes

    @invariant()
    def idle_unless_failed(self):
        assert self.client.state is (State.FAILED if self.failed else State.IDLE)


TestClientMachine = ClientMachine.TestCase
TestClientMachine.settings = settings(max_examples=150, stateful_step_count=25, deadline=None)
