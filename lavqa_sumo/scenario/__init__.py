"""Scenario files: the TOML schema of a conflict situation on a SUMO network, loading and checking it."""
