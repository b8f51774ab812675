"""Layer 1, core: errors, regular-file reading with caps, atomic writes, version floors, worker processes,
C-buffer checks, labels and the safe expression parser.  It imports nothing of the toolkit.
"""
