"""sim: the printer's side of the wire in software: simulated firmware, a virtual serial port, faults."""
