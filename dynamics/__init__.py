"""dynamics package (work in progress)."""
