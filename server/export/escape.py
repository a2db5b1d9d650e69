"""Spreadsheet formula injection: a text cell that a spreadsheet would run as a formula.

A cell starting with ``=``, ``+``, ``-``, ``@``, a tab or a carriage return is evaluated by
Excel, LibreOffice and Google Sheets. Such text gets a leading apostrophe, which spreadsheets
show as text and which any analysis can strip. Only text is escaped: numbers (a negative reward
among them) are written as numbers.
"""

from __future__ import annotations

FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def escape_cell(value: str) -> str:
    """``value`` safe to open in a spreadsheet."""
    return "'" + value if value.startswith(FORMULA_STARTS) else value
