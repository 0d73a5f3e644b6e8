"""Stage 6: running experiments: the config, the generation loop, run, resume, sweep, checkpoints."""

#: What ``gaitevo resume --set`` may change: settings of the loop, not of what it
#: simulates or of the algorithm's state (so every checkpoint still restores).
RESUME_KEYS = ("time_limit_s", "generations", "export", "stop_at_walker", "walker_share",
               "walker_worlds", "walker_candidates", "walker_strength", "checkpoint.every",
               "checkpoint.max_to_keep")
