"""Backends: what the executor and the skills run on (MuJoCo here; hardware behind the same API)."""
