"""fab: masks, film cut files, print jobs and the operator CLI; the only package that wires the others."""

__version__ = "0.1.0"
