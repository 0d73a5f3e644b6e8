# The robust search on one NVIDIA GPU: gaitevo's defaults (the built-in gait, four
# worlds a generation, the walker check in the robustness table's sorts of world,
# the 32 best parents scored again each generation) on MuJoCo Warp at four times the
# CPU's population. On one H100 (2026-12-22) it found robust walkers of the built-in
# gait for seeds 1 and 2 in 185 and 140 s, start-up and compilation included (98 and
# 94 % of 50 native worlds with every perturbation at once); seed 0 had none in 250 s
# (docs/RESULTS.md, "On a GPU"). A full-length generation takes 4.2 s there (7.3 s
# with the walker check) against about 40 s on 2 CPU cores.
# Needs warp-lang (pip install 'gaitevo[warp]'); any capture or robot as usual:
#   gaitevo run gpu [--set 'reference.files=[cmu:02_01]']
name: gpu
backend: mjx
population: 512
walker_in_batch: true    # the check's 64 episodes in the next generation's batch
physics:
  impl: warp
