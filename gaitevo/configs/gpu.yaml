# The robust search on one NVIDIA GPU: gaitevo's defaults (the built-in gait, four
# worlds a generation, the walker check in the robustness table's sorts of world at
# 85 %, the 32 best parents scored again each generation) on MuJoCo Warp at four
# times the CPU's population, the check's 64 episodes run in the next generation's
# batch (a generation with a check 4.4-4.7 s on an H100, against 7.3 s on its own).
# The default's controller and stride (one symmetric network for both legs, 1.2 leg
# lengths): robust walkers of the built-in gait in 3 of 4 runs of seeds 0-2 (one H200:
# seed 0 alone, the walker check passed at 137 s, 169 s the whole process; seeds 1 and 2
# beside a second run, 322-361 s; seed 0 beside a second run on an H100: none in 280 s),
# human-likeness 58-63 where the plain network at 0.8 leg lengths gave 32-43
# (docs/BENCHMARKS.md); about 40 s a generation on 2 CPU cores. MuJoCo Warp's episodes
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
