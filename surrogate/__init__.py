"""surrogate package (work in progress)."""
