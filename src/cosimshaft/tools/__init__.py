"""Scripts that make the shipped data files (run with ``python -m cosimshaft.tools.<name>``)."""
