"""System tests: the real daemon in processes, watched and commanded over zenoh."""
