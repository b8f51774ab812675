"""Run folders, per-run metrics (Table 3's peaks, IAE, settling) and fuzzy firing traces: what a finished run is
made into.  It reads the simulation layer's results; it knows no report.
"""
