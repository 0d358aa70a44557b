"""Closed loops in one process, in simulated time: `hilrig sim` and the tools' batch runs."""
