"""The service layer: study logic over the database.

Services never commit; the caller's
session owns the transaction (one per request).
"""
