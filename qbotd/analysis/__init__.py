"""Runs judged after the fact: export to tables, and a recorded run beside its simulation."""
