"""The running daemon: the fixed-rate loop, the per-tick work, the service lifecycle, requests
from other threads.
"""
