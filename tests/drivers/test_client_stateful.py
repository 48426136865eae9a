"""A hypothesis state machine over the client and the scripted firmware: whatever faults hit the lines,
every command the client reports done was executed by the firmware exactly once, in order, and the link ends
idle; a query's answer is its own (M114 reports the Z of the last move); a fault it cannot survive fails the
link loudly (never silently). The firmware's answers come before, on or after its ok, with plain, ADVANCED_OK
or Repetier oks: every combination is drawn."""

from hypothesis import settings, strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from driver_fakes import FakeClock, FakePort, MiniMarlin
from drivers.client import GcodeClient, State
from drivers.errors import PrinterError
from drivers.gcode import parse_position

COMMANDS = ["G90", "M105", "M400", "G1 Z1.000 F60", "G1 Z0.500 F60", "M106 S255", "M107", "G4 P100"]
RECOVERABLE = ["drop", "corrupt", "lose_ok", "resend_no_ok", "busy:3"]


class ClientMachine(RuleBasedStateMachine):
    @initialize(order=st.sampled_from(MiniMarlin.ORDERS), ok_style=st.sampled_from(MiniMarlin.OK_STYLES))
    def connect(self, order, ok_style):
        self.clock = FakeClock()
        self.fw = MiniMarlin(self.clock, order=order, ok_style=ok_style)
        self.client = GcodeClient(FakePort(self.fw), self.clock)
        self.client.connect()
        assert self.client.capabilities.get("EMERGENCY_PARSER") == "1"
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
    @rule(fault=st.none() | st.sampled_from(RECOVERABLE))
    def position(self, fault):
        """M400 then M114: the position reported is the fw's, from this M114's own answer."""
        self.send("M400", None)
        if fault:
            self.fw.script[self.fw.count + 1] = fault
        response = self.client.command("M114", expect=r"\bZ:\s*-?\d")
        self.done.append("M114")
        found = [pos for pos in map(parse_position, response.lines) if pos is not None]
        if fault == "lose_ok" and self.fw.order == "ok_line":
            assert found == []  # the answer went with the lost ok: the response has none (ZStage asks again)
        else:
            assert [pos.z_mm for pos in found] == [self.fw.z_mm], response.lines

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
