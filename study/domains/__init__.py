"""Domains: functions that build ICPL games from plain parameters."""
