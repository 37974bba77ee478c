"""Trials: the in-memory trial type, channel names and file readers / writers.

Knows units and channel names; nothing of Exudyn.
"""
