"""Benchmarks, each printing ours beside the simple way in one run: ``python -m qbotd.bench``
(the loop), ``qbotd bench`` (the whole daemon).
"""
