"""Stage 6: running experiments (evolution loop; configs, checkpoints, export to come)."""
