import json

import sim
from sim.ledger import Ledger


def test_json_round_trip_and_queries():
    led = Ledger()
    led.add(0.0, "power_on", 40000)
    led.add(8.1, "homed", 0)
    led.add(9.0, "z", 50)
    led.add(9.5, "light_on", 50, power=255)
    led.add(12.5, "light_off", 50)
    led.add(13.0, "light_on", 50, power=128)
    led.add(14.0, "reset", 50, detail="fault")
    back = Ledger.from_json(led.to_json())
    assert back.events == led.events
    assert back.exposures() == [(50, 9.5, 12.5), (50, 13.0, None)]  # still on: a reset event alone is not light_off
    assert back.z_reached() == [(0, 8.1), (50, 9.0)]
    assert back.homings() == [8.1] and back.resets() == [14.0]
    data = json.loads(led.to_json())
    assert data["format"] == "fab4d-sim-ledger/1" and data["exposures"][0] == [50, 9.5, 12.5]


def test_simulator_ledger_saves(tmp_path, ready):
    printer, host = ready()
    host.send("M106")
    host.send("M107")
    path = tmp_path / "l.json"
    printer.ledger.save(path)
    assert len(Ledger.from_json(path.read_text()).exposures()) == 1
