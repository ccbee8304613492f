"""Missions that change while they run: robots that fail or join, and their metrics."""
