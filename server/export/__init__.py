"""A study's stored record as analysis data.

``records`` reads every participant's session in a few queries, ``metrics`` derives what the
paper reports (the return and % of optimal of every round, the belief's summary), ``tables``
and ``codebook`` lay it out as flat tables, and ``bundle`` writes them as CSV and JSON with the
study files. The experimenter's dashboard reads the same records and metrics, so the numbers on
the screen and in the export are computed once, the same way.
"""
