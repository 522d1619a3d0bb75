"""The ``hanoi-tamp`` command line."""
