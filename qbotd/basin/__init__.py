"""``qbotd basin``: the region of start poses from which the controller converges, swept on a
grid.
"""
