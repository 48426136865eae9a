import sys
import pathlib

sys.path.insert(0, str(pathlib.Path(__file__).parent))

import pytest  # noqa: E402


@pytest.fixture
def pty_printer(tmp_path):
    """Start simulated printers on real ptys (pty_sim.pty_servers); every one is ended after the test."""
    from pty_sim import pty_servers

    start, close = pty_servers(tmp_path)
    yield start
    close()
