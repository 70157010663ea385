"""Includable MJCF pieces for the task objects."""
