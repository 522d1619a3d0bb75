"""The simulated world: scenes, instances, randomization, perception."""
