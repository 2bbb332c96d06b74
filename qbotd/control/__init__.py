"""The control law and what it acts on: estimate, filter, safety checks, start gate, tables.
Pure: no threads, no I/O.
"""
