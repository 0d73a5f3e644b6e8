# The robust search on one NVIDIA GPU: gaitevo's defaults (the built-in gait, four
# worlds a generation, the walker check in the robustness table's worlds at 85 %,
# the 32 best parents scored again each generation) on MuJoCo Warp at four
# times the CPU's population, the check's 64 episodes run in the next generation's
# batch (a generation with a check 4.4-4.7 s on an H100, against 7.3 s on its own).
# The default's controller, stride and feet (one symmetric network for both legs, 1.2
# leg lengths, feet that collide): robust walkers of the built-in gait in each of seeds
# 0-2 (one H200, one run at a time: 213, 277, 328 s the whole process, the first with a
# cold Warp kernel cache; the walker check of before, in the episodes' worlds),
# human-likeness 53 (docs/BENCHMARKS.md); about 40 s a
# generation on 2 CPU cores. MuJoCo Warp's episodes
# are not the same to the last bit from run to run (its contact order and sums), so two
# runs of one seed part after a few generations; the CPU backends are bit for bit.
# Needs pip install 'gaitevo[gpu]'; any capture or robot as usual:
#   gaitevo run gpu [--set 'reference.files=[cmu:02_01]']
name: gpu
backend: mjx
population: 512
walker_in_batch: true    # the walker check's episodes in the next generation's batch
physics:
  impl: warp
