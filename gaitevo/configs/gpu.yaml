# The robust search on one NVIDIA GPU: gaitevo's defaults (the built-in gait, four
# worlds a generation, the walker check in the robustness table's sorts of world at
# 85 %, the 32 best parents scored again each generation) on MuJoCo Warp at four
# times the CPU's population, the check's 64 episodes run in the next generation's
# batch (a generation with a check 4.4-4.7 s there, against 7.3 s on its own). On one
# H100 (2026-12-22) it found robust walkers of the built-in gait for seeds 1, 2 and 3
# in 141, 290 and 293 s, the whole process on a warm compilation cache (a cold one,
# a machine's first run, adds about 53 s); with a 75 % check seeds 0 and 1 in 176 s
# (cold) and 141 s, and walkers of seeds 2 and 3 that were not robust
# (docs/RESULTS.md, "On a GPU"). About 40 s a generation on 2 CPU cores.
# Needs warp-lang (pip install 'gaitevo[warp]'); any capture or robot as usual:
#   gaitevo run gpu [--set 'reference.files=[cmu:02_01]']
name: gpu
backend: mjx
population: 512
walker_in_batch: true    # the walker check's episodes in the next generation's batch
physics:
  impl: warp
