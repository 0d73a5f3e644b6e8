"""Stage 7: what a finished run's folder says (its files only, never the loop's internals)."""
