"""The simulated robot and the jobs that run the daemon against it: ``qbotd sim`` (world
simulator) and ``qbotd simulate`` (in-process).
"""
