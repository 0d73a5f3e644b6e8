# The robust search on one NVIDIA GPU: gaitevo's defaults (the built-in gait, four
# worlds a generation) on MuJoCo Warp at four times the CPU's population, with the
# walker check and search it was measured with: 16 fresh worlds of evolution's kind,
# the best of four candidates, no parents scored again. On one H100 it found a robust
# walker of the built-in gait in under five minutes, compilation included, for 4 of
# 6 seeds (docs/RESULTS.md, "On a GPU"); a full-length generation takes 4-5 s there
# against 40 s on 2 CPU cores. The CPU default's check in the table's worlds and its
# reevaluation (2026-12-22) have not run on a GPU yet.
# Needs warp-lang (pip install 'gaitevo[warp]'); any capture or robot as usual:
#   gaitevo run gpu [--set 'reference.files=[cmu:02_01]']
name: gpu
backend: mjx
population: 512
walker_rescore: false      # as measured (the CPU's A/B of it came after the GPU sitting)
walker_worlds: 16
walker_candidates: 4
walker_apart: false
algorithm:
  reevaluate: false
physics:
  impl: warp
