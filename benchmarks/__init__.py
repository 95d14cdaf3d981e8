"""Reproducible measurements. ``python -m benchmarks`` (``make benchmarks``) writes a JSON report."""
