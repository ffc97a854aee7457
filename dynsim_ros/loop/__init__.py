"""Closed-loop scenarios: configuration, offline runner and online runner."""
