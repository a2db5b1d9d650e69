"""The study report: an export bundle turned into the paper's Figure 5 and its tables.

``load`` reads a bundle's CSV files with the types its codebook gives, ``stats`` computes the
means and standard errors per partner, ``figures`` draws the PNGs (matplotlib, Agg) and
``page`` writes ``report.md`` and ``report.html``.
"""
