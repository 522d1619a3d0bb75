"""The skill library (GoTo, GoTo-with-box, Pickup, Place); each skill drives the shared WBC."""
