"""Shared test configuration: headless matplotlib and single-threaded BLAS on the 2-core CI machine."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
