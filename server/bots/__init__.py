"""Bots: simulated humans from ``study/`` playing whole sessions through the HTTP API."""
