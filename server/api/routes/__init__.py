"""Routers of short handlers; the work is in ``server.services``."""
