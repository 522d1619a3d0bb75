"""hanoi-tamp: PDDL-planned box rearrangement for humanoids, executed through one shared WBC."""

__version__ = "0.1.0"
