"""fem package (work in progress)."""
